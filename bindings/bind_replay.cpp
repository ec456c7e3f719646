// The replay buffers (uniform and prioritized), with the stream their samples come from.
#include <pybind11/stl.h>

#include "common.hpp"
#include "pendulum/learning/prioritized_replay_buffer.hpp"
#include "pendulum/learning/replay_buffer.hpp"

namespace pendulum_bindings {

using namespace pendulum;

namespace {

// A buffer together with the stream its samples are drawn from.
template <class Buffer>
struct WithRng {
  Buffer buffer;
  Rng rng;
};
using PyReplayBuffer = WithRng<ReplayBuffer>;
using PyPrioritizedReplayBuffer = WithRng<PrioritizedReplayBuffer>;

py::dict batch_dict(const TransitionBatch& batch, int obs_dim, int action_dim) {
  const auto n = static_cast<py::ssize_t>(batch.size);
  auto mat = [n](const std::vector<float>& v, int cols) {
    return py::array_t<float>({n, static_cast<py::ssize_t>(cols)}, v.data());
  };
  auto vec = [n](const std::vector<float>& v) { return py::array_t<float>(n, v.data()); };
  py::dict d;
  d["obs"] = mat(batch.obs, obs_dim);
  d["action"] = mat(batch.action, action_dim);
  d["reward"] = vec(batch.reward);
  d["next_obs"] = mat(batch.next_obs, obs_dim);
  d["terminated"] = vec(batch.terminated);
  d["truncated"] = vec(batch.truncated);
  d["discount"] = vec(batch.discount);
  d["weight"] = vec(batch.weight);
  d["index"] = py::array_t<std::int64_t>(n, batch.index.data());
  return d;
}

// What both buffers share: size, capacity and add.
template <class PyBuffer>
void bind_common(py::class_<PyBuffer>& cls) {
  cls.def("__len__", [](const PyBuffer& b) { return b.buffer.size(); })
      .def_property_readonly("capacity", [](const PyBuffer& b) { return b.buffer.capacity(); })
      .def_property_readonly("position", [](const PyBuffer& b) { return b.buffer.storage().position(); })
      .def("add",
           [](PyBuffer& b, py::handle obs, py::handle action, float reward, py::handle next_obs, bool terminated,
              bool truncated, float discount) {
             const auto& st = b.buffer.storage();
             FloatArray o = FloatArray::ensure(obs), a = FloatArray::ensure(action), n = FloatArray::ensure(next_obs);
             auto check = [](const FloatArray& x, int dim, const char* what) {
               if (!x || x.size() != dim) throw py::value_error(std::string(what) + " must have " + std::to_string(dim) + " values");
             };
             check(o, st.obs_dim(), "obs");
             check(n, st.obs_dim(), "next_obs");
             check(a, st.action_dim(), "action");
             b.buffer.add(o.data(), a.data(), reward, n.data(), terminated, truncated, discount);
           },
           py::arg("obs"), py::arg("action"), py::arg("reward"), py::arg("next_obs"), py::arg("terminated"),
           py::arg("truncated") = false, py::arg("discount") = 1.0f);
}

}  // namespace

void bind_replay(py::module_& m) {
  py::class_<PyReplayBuffer> uniform(m, "ReplayBuffer", "Uniform ring replay buffer (float32 storage).");
  uniform.def(py::init([](std::size_t capacity, int obs_dim, int action_dim, std::uint64_t seed) {
               return PyReplayBuffer{ReplayBuffer(capacity, obs_dim, action_dim), Rng(seed)};
             }),
             py::arg("capacity"), py::arg("obs_dim"), py::arg("action_dim") = 1, py::arg("seed") = 0);
  bind_common(uniform);
  uniform.def("sample",
              [](PyReplayBuffer& b, std::size_t batch_size) {
                TransitionBatch batch;
                b.buffer.sample(batch_size, b.rng, batch);
                return batch_dict(batch, b.buffer.storage().obs_dim(), b.buffer.storage().action_dim());
              },
              py::arg("batch_size"), "Uniform sample with replacement: dict of float32 arrays.");

  py::class_<PyPrioritizedReplayBuffer> per(m, "PrioritizedReplayBuffer",
                                            "Proportional prioritized replay on a sum tree (Schaul et al. 2016).");
  per.def(py::init([](std::size_t capacity, int obs_dim, int action_dim, double alpha, double eps, std::uint64_t seed) {
           return PyPrioritizedReplayBuffer{PrioritizedReplayBuffer(capacity, obs_dim, action_dim, alpha, eps), Rng(seed)};
         }),
         py::arg("capacity"), py::arg("obs_dim"), py::arg("action_dim") = 1, py::arg("alpha") = 0.6,
         py::arg("eps") = 1e-6, py::arg("seed") = 0);
  bind_common(per);
  per.def_property_readonly("max_priority", [](const PyPrioritizedReplayBuffer& b) { return b.buffer.max_priority(); })
      .def_property_readonly("priorities",
                             [](const PyPrioritizedReplayBuffer& b) {
                               py::array_t<double> p(static_cast<py::ssize_t>(b.buffer.size()));
                               for (std::size_t i = 0; i < b.buffer.size(); ++i) p.mutable_at(i) = b.buffer.tree().get(i);
                               return p;
                             },
                             "Sampling priorities p_i = (|delta| + eps)^alpha of the stored transitions.")
      .def("sample",
           [](PyPrioritizedReplayBuffer& b, std::size_t batch_size, double beta) {
             TransitionBatch batch;
             b.buffer.sample(batch_size, beta, b.rng, batch);
             return batch_dict(batch, b.buffer.storage().obs_dim(), b.buffer.storage().action_dim());
           },
           py::arg("batch_size"), py::arg("beta") = 0.4,
           "Stratified proportional sample; 'weight' holds the normalized importance weights.")
      .def("update_priorities",
           [](PyPrioritizedReplayBuffer& b, py::array_t<std::int64_t, py::array::c_style | py::array::forcecast> index,
              py::handle td_error) {
             if (index.ndim() != 1) throw py::value_error("index must be 1-D");
             const DoubleArray td = checked_values(td_error, index.size(), "td_error");
             b.buffer.update_priorities(index.data(), td.data(), static_cast<std::size_t>(index.size()));
           },
           py::arg("index"), py::arg("td_error"));
  m.def("annealed_beta", &annealed_beta, py::arg("beta0"), py::arg("step"), py::arg("steps"),
        "Importance exponent annealed linearly from beta0 to 1 over `steps` steps.");
}

}  // namespace pendulum_bindings
