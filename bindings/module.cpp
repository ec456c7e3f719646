// pendulum_core._core: thin pybind11 declarations over the header-only core.
// numpy in, numpy out; C++ std::invalid_argument surfaces as ValueError.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pendulum/pendulum.hpp"

namespace py = pybind11;
using namespace pendulum;

namespace {

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;


// Hands a vector's buffer to numpy without copying it.
py::array_t<double> into_numpy(std::vector<double>&& v) {
  auto* owned = new std::vector<double>(std::move(v));
  py::capsule release(owned, [](void* ptr) { delete static_cast<std::vector<double>*>(ptr); });
  return py::array_t<double>(owned->size(), owned->data(), release);
}

// A 1-D float64 view of `a` with exactly n entries, all finite; ValueError naming `what` otherwise.
DoubleArray checked_vector(py::handle a, py::ssize_t n, const char* what, bool allow_column = false) {
  DoubleArray arr = DoubleArray::ensure(a);
  if (!arr) throw py::type_error(std::string(what) + " must be a numeric array");
  const bool column = allow_column && arr.ndim() == 2 && arr.shape(1) == 1;
  if (!(arr.ndim() == 1 || column) || (n >= 0 && arr.shape(0) != n)) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < arr.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(arr.shape(i));
    shape += arr.ndim() == 1 ? ",)" : ")";
    throw py::value_error(std::string(what) + " must have shape (" + (n >= 0 ? std::to_string(n) : "n") +
                          ",)" + (allow_column ? " or (" + std::to_string(n) + ", 1)" : "") + ", got " + shape);
  }
  const double* p = arr.data();
  for (py::ssize_t i = 0; i < arr.shape(0); ++i) {
    if (!std::isfinite(p[i])) {
      throw py::value_error(std::string(what) + "[" + std::to_string(i) + "] is not finite (" +
                            std::to_string(p[i]) + ")");
    }
  }
  return arr;
}

double checked_scalar_action(py::handle a) {
  DoubleArray arr = DoubleArray::ensure(a);
  if (!arr) throw py::type_error("action must be a number or an array of one number");
  if (arr.size() != 1 || arr.ndim() > 1) {
    throw py::value_error("action must be a scalar or have shape (1,), got " + std::to_string(arr.size()) +
                          " values");
  }
  const double v = arr.data()[0];
  if (!std::isfinite(v)) throw py::value_error("action is not finite (" + std::to_string(v) + ")");
  return v;
}

py::array_t<double> observation_array(const Observation& o, int dim) { return py::array_t<double>(dim, o.data()); }

py::dict step_info(const StepOutcome& r) {
  py::dict info;
  info["tau_nc"] = r.tau_nc;
  info["tau"] = r.tau;
  info["cop"] = r.cop;
  info["com"] = r.com;
  return info;
}

py::dict trajectory_dict(Trajectory&& tr) {
  py::dict d;
  d["t"] = into_numpy(std::move(tr.t));
  d["theta"] = into_numpy(std::move(tr.theta));
  d["omega"] = into_numpy(std::move(tr.omega));
  d["action"] = into_numpy(std::move(tr.action));
  d["tau_nc"] = into_numpy(std::move(tr.tau_nc));
  d["tau"] = into_numpy(std::move(tr.tau));
  d["cop"] = into_numpy(std::move(tr.cop));
  d["com"] = into_numpy(std::move(tr.com));
  d["reward"] = into_numpy(std::move(tr.reward));
  d["terminated"] = tr.terminated;
  return d;
}

// Runs `policy` on a validated model from the given or drawn initial state.
template <class Policy>
py::dict run_simulation(const Params& p, Policy&& policy, int n_steps, std::uint64_t seed, py::object xi,
                        py::object theta0, py::object omega0, bool stop_on_fall) {
  const Model model(p);
  if (n_steps < 0) throw py::value_error("n_steps must be >= 0, got " + std::to_string(n_steps));
  Rng rng(seed);
  State initial = model.initial_state(rng);
  if (!theta0.is_none()) initial.theta = theta0.cast<double>();
  if (!omega0.is_none()) initial.omega = omega0.cast<double>();
  if (!std::isfinite(initial.theta) || !std::isfinite(initial.omega)) {
    throw py::value_error("theta0 and omega0 must be finite");
  }
  DoubleArray noise;
  const double* xi_ptr = nullptr;
  if (!xi.is_none()) {
    noise = checked_vector(xi, n_steps, "xi");
    xi_ptr = noise.data();
  }
  Trajectory tr;
  {
    py::gil_scoped_release release;
    tr = simulate(model, policy, n_steps, initial, rng, xi_ptr, stop_on_fall);
  }
  return trajectory_dict(std::move(tr));
}

// A buffer together with the stream its samples are drawn from.
struct PyReplayBuffer {
  ReplayBuffer buffer;
  Rng rng;
};
struct PyPrioritizedReplayBuffer {
  PrioritizedReplayBuffer buffer;
  Rng rng;
};

template <class Buffer>
void add_transition(Buffer& b, py::handle obs, py::handle action, float reward, py::handle next_obs,
                    bool terminated, bool truncated, float discount) {
  const auto& st = b.storage();
  FloatArray o = FloatArray::ensure(obs), a = FloatArray::ensure(action), n = FloatArray::ensure(next_obs);
  if (!o || o.size() != st.obs_dim()) throw py::value_error("obs must have " + std::to_string(st.obs_dim()) + " values");
  if (!n || n.size() != st.obs_dim()) {
    throw py::value_error("next_obs must have " + std::to_string(st.obs_dim()) + " values");
  }
  if (!a || a.size() != st.action_dim()) {
    throw py::value_error("action must have " + std::to_string(st.action_dim()) + " values");
  }
  b.add(o.data(), a.data(), reward, n.data(), terminated, truncated, discount);
}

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

std::vector<DenseLayer> layers_from_python(const py::list& specs) {
  std::vector<DenseLayer> layers;
  for (std::size_t j = 0; j < specs.size(); ++j) {
    py::dict spec = specs[j].cast<py::dict>();
    for (auto item : spec) {
      const auto key = item.first.cast<std::string>();
      if (key != "weight" && key != "bias" && key != "activation" && key != "norm_gain" && key != "norm_bias" &&
          key != "norm_eps") {
        throw py::value_error("layer " + std::to_string(j) + ": unknown key '" + key +
                              "' (known: weight, bias, activation, norm_gain, norm_bias, norm_eps)");
      }
    }
    if (!spec.contains("weight") || !spec.contains("bias")) {
      throw py::value_error("layer " + std::to_string(j) + " needs 'weight' and 'bias'");
    }
    DenseLayer L;
    L.weight = spec["weight"].cast<Eigen::MatrixXd>();
    L.bias = spec["bias"].cast<Eigen::VectorXd>();
    if (spec.contains("activation")) L.activation = activation_from_name(spec["activation"].cast<std::string>());
    if (spec.contains("norm_gain")) L.norm_gain = spec["norm_gain"].cast<Eigen::VectorXd>();
    if (spec.contains("norm_bias")) L.norm_bias = spec["norm_bias"].cast<Eigen::VectorXd>();
    if (spec.contains("norm_eps")) L.norm_eps = spec["norm_eps"].cast<double>();
    layers.push_back(std::move(L));
  }
  return layers;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "Compiled core of pendulum_core: the stance model, its environments, replay buffers, "
            "MLP inference and closed-loop simulation. Use it through the pendulum_core package.";

  // ---- Params ------------------------------------------------------------------------
  auto params = py::class_<Params>(m, "Params", "Model parameters (shared/spec/model.md); SI units.");
  params.def(py::init<>());
  for_each_field([&](const char* name, auto member, const char* doc) { params.def_readwrite(name, member, doc); });
  params.def("validate", [](const Params& p) { validate(p); },
             "Raise ValueError naming the first invalid field.");
  params.def_property_readonly("effective_inertia", &Params::effective_inertia, "I actually used, kg m^2");
  params.def_property_readonly("observation_dim", &Params::observation_dim);
  params.def("__copy__", [](const Params& p) { return Params(p); });
  params.def("__deepcopy__", [](const Params& p, py::dict) { return Params(p); }, py::arg("memo"));
  params.def(py::pickle(
      [](const Params& p) {
        py::dict d;
        for_each_field([&](const char* name, auto member, const char*) { d[name] = p.*member; });
        return d;
      },
      [](py::dict d) {
        Params p;
        for_each_field([&](const char* name, auto member, const char*) {
          if (d.contains(name)) p.*member = d[name].cast<std::remove_reference_t<decltype(p.*member)>>();
        });
        return p;
      }));
  m.def("param_fields", [] {
    py::list out;
    for_each_field([&](const char* name, auto, const char* doc) { out.append(py::make_tuple(name, doc)); });
    return out;
  }, "[(name, description)] of every Params field, in order.");

  // ---- State ------------------------------------------------------------------------
  py::class_<State>(m, "State", "Mutable state of one environment.")
      .def(py::init([](double theta, double omega, double tau, int step) { return State{theta, omega, tau, step}; }),
           py::arg("theta") = 0.0, py::arg("omega") = 0.0, py::arg("tau") = 0.0, py::arg("step") = 0)
      .def_readwrite("theta", &State::theta, "lean angle, rad")
      .def_readwrite("omega", &State::omega, "angular velocity, rad/s")
      .def_readwrite("tau", &State::tau, "filter state tau(t-1), N m")
      .def_readwrite("step", &State::step, "steps since reset")
      .def("__repr__", [](const State& s) {
        return "State(theta=" + std::to_string(s.theta) + ", omega=" + std::to_string(s.omega) +
               ", tau=" + std::to_string(s.tau) + ", step=" + std::to_string(s.step) + ")";
      });

  // ---- Environment ------------------------------------------------------------------
  py::class_<Environment>(m, "Environment", "One stance environment with its own seeded noise stream.")
      .def(py::init<const Params&, std::uint64_t>(), py::arg("params") = Params(), py::arg("seed") = 0)
      .def_property_readonly("params", &Environment::params)
      .def_property_readonly("observation_dim", [](const Environment& e) { return e.model().observation_dim(); })
      .def_property("state", &Environment::state, &Environment::set_state)
      .def("observation", [](const Environment& e) { return observation_array(e.observation(), e.model().observation_dim()); })
      .def("reset",
           [](Environment& e, py::object seed) {
             const Observation o = seed.is_none() ? e.reset() : e.reset(seed.cast<std::uint64_t>());
             return observation_array(o, e.model().observation_dim());
           },
           py::arg("seed") = py::none(),
           "Draw a new initial state; with a seed, reseed the stream first. Returns the observation.")
      .def("step",
           [](Environment& e, py::handle action, py::object xi) {
             const double a = checked_scalar_action(action);
             StepResult r;
             if (xi.is_none()) {
               r = e.step(a);
             } else {
               const double x = xi.cast<double>();
               if (!std::isfinite(x)) throw py::value_error("xi is not finite");
               r = e.step(a, x);
             }
             return py::make_tuple(observation_array(r.observation, e.model().observation_dim()),
                                   r.outcome.reward, r.outcome.terminated, r.outcome.truncated,
                                   step_info(r.outcome));
           },
           py::arg("action"), py::arg("xi") = py::none(),
           "Returns (obs, reward, terminated, truncated, info{tau_nc, tau, cop, com}). "
           "xi replaces the stream's standard-normal draw for this step.");

  // ---- BatchEnvironment -------------------------------------------------------------
  py::class_<BatchEnvironment>(m, "BatchEnvironment",
                               "N independent environments stepped by one call; environment i after "
                               "reset(seed) follows Environment(params, seed + i).")
      .def(py::init<const Params&, int, std::uint64_t, bool>(), py::arg("params") = Params(),
           py::arg("num_envs") = 1, py::arg("seed") = 0, py::arg("autoreset") = true)
      .def_property_readonly("num_envs", &BatchEnvironment::size)
      .def_property_readonly("observation_dim", &BatchEnvironment::observation_dim)
      .def_property_readonly("autoreset", &BatchEnvironment::autoreset)
      .def_property_readonly("params", [](const BatchEnvironment& b) { return b.model().params(); })
      .def_property_readonly("states", [](const BatchEnvironment& b) { return b.states(); })
      .def("observation",
           [](const BatchEnvironment& b) {
             py::array_t<double> obs({b.size(), b.observation_dim()});
             b.observe(obs.mutable_data());
             return obs;
           })
      .def("reset",
           [](BatchEnvironment& b, py::object seed) {
             if (seed.is_none()) {
               b.redraw();
             } else {
               b.reset(seed.cast<std::uint64_t>());
             }
             py::array_t<double> obs({b.size(), b.observation_dim()});
             b.observe(obs.mutable_data());
             return obs;
           },
           py::arg("seed") = py::none(),
           "Reseed environment i with seed + i (or, with no seed, draw from the continuing streams); "
           "returns observations (n, obs_dim).")
      .def("reset_one", &BatchEnvironment::reset_one, py::arg("index"), py::arg("seed"))
      .def("step",
           [](BatchEnvironment& b, py::handle actions) {
             const py::ssize_t n = b.size(), d = b.observation_dim();
             DoubleArray a = checked_vector(actions, n, "actions", true);
             py::array_t<double> obs({n, d}), final_obs({n, d});
             py::array_t<double> reward(n), tau_nc(n), tau(n), cop(n), com(n);
             py::array_t<bool> terminated(n), truncated(n);
             BatchStepOutput out;
             out.observation = obs.mutable_data();
             out.final_observation = final_obs.mutable_data();
             out.reward = reward.mutable_data();
             out.terminated = reinterpret_cast<std::uint8_t*>(terminated.mutable_data());
             out.truncated = reinterpret_cast<std::uint8_t*>(truncated.mutable_data());
             out.tau_nc = tau_nc.mutable_data();
             out.tau = tau.mutable_data();
             out.cop = cop.mutable_data();
             out.com = com.mutable_data();
             {
               py::gil_scoped_release release;
               b.step(a.data(), out);
             }
             py::dict info;
             info["final_observation"] = final_obs;
             info["tau_nc"] = tau_nc;
             info["tau"] = tau;
             info["cop"] = cop;
             info["com"] = com;
             return py::make_tuple(obs, reward, terminated, truncated, info);
           },
           py::arg("actions"),
           "actions (n,) -> (obs (n, d), reward (n,), terminated (n,), truncated (n,), info). With "
           "autoreset, obs of a finished environment is its reset observation and "
           "info['final_observation'] its last one.");

  // ---- Replay buffers ---------------------------------------------------------------
  py::class_<PyReplayBuffer>(m, "ReplayBuffer", "Uniform ring replay buffer (float32 storage).")
      .def(py::init([](std::size_t capacity, int obs_dim, int action_dim, std::uint64_t seed) {
             return PyReplayBuffer{ReplayBuffer(capacity, obs_dim, action_dim), Rng(seed)};
           }),
           py::arg("capacity"), py::arg("obs_dim"), py::arg("action_dim") = 1, py::arg("seed") = 0)
      .def("__len__", [](const PyReplayBuffer& b) { return b.buffer.size(); })
      .def_property_readonly("capacity", [](const PyReplayBuffer& b) { return b.buffer.capacity(); })
      .def_property_readonly("position", [](const PyReplayBuffer& b) { return b.buffer.storage().position(); })
      .def("add",
           [](PyReplayBuffer& b, py::handle obs, py::handle action, float reward, py::handle next_obs,
              bool terminated, bool truncated, float discount) {
             add_transition(b.buffer, obs, action, reward, next_obs, terminated, truncated, discount);
           },
           py::arg("obs"), py::arg("action"), py::arg("reward"), py::arg("next_obs"), py::arg("terminated"),
           py::arg("truncated") = false, py::arg("discount") = 1.0f)
      .def("sample",
           [](PyReplayBuffer& b, std::size_t batch_size) {
             TransitionBatch batch;
             b.buffer.sample(batch_size, b.rng, batch);
             return batch_dict(batch, b.buffer.storage().obs_dim(), b.buffer.storage().action_dim());
           },
           py::arg("batch_size"), "Uniform sample with replacement: dict of float32 arrays.");

  py::class_<PyPrioritizedReplayBuffer>(m, "PrioritizedReplayBuffer",
                                        "Proportional prioritized replay on a sum tree (Schaul et al. 2016).")
      .def(py::init([](std::size_t capacity, int obs_dim, int action_dim, double alpha, double eps,
                       std::uint64_t seed) {
             return PyPrioritizedReplayBuffer{PrioritizedReplayBuffer(capacity, obs_dim, action_dim, alpha, eps),
                                              Rng(seed)};
           }),
           py::arg("capacity"), py::arg("obs_dim"), py::arg("action_dim") = 1, py::arg("alpha") = 0.6,
           py::arg("eps") = 1e-6, py::arg("seed") = 0)
      .def("__len__", [](const PyPrioritizedReplayBuffer& b) { return b.buffer.size(); })
      .def_property_readonly("capacity", [](const PyPrioritizedReplayBuffer& b) { return b.buffer.capacity(); })
      .def_property_readonly("max_priority", [](const PyPrioritizedReplayBuffer& b) { return b.buffer.max_priority(); })
      .def_property_readonly("priorities",
                             [](const PyPrioritizedReplayBuffer& b) {
                               py::array_t<double> p(static_cast<py::ssize_t>(b.buffer.size()));
                               for (std::size_t i = 0; i < b.buffer.size(); ++i) p.mutable_at(i) = b.buffer.tree().get(i);
                               return p;
                             },
                             "Sampling priorities p_i = (|delta| + eps)^alpha of the stored transitions.")
      .def("add",
           [](PyPrioritizedReplayBuffer& b, py::handle obs, py::handle action, float reward, py::handle next_obs,
              bool terminated, bool truncated, float discount) {
             add_transition(b.buffer, obs, action, reward, next_obs, terminated, truncated, discount);
           },
           py::arg("obs"), py::arg("action"), py::arg("reward"), py::arg("next_obs"), py::arg("terminated"),
           py::arg("truncated") = false, py::arg("discount") = 1.0f)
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
             DoubleArray td = checked_vector(td_error, index.size(), "td_error");
             if (index.ndim() != 1) throw py::value_error("index must be 1-D");
             b.buffer.update_priorities(index.data(), td.data(), static_cast<std::size_t>(index.size()));
           },
           py::arg("index"), py::arg("td_error"));
  m.def("annealed_beta", &annealed_beta, py::arg("beta0"), py::arg("step"), py::arg("steps"),
        "Importance exponent annealed linearly from beta0 to 1 over `steps` steps.");

  // ---- MLP inference ----------------------------------------------------------------
  py::class_<Mlp>(m, "Mlp", "Dense MLP forward pass in Eigen (float64), for trained actors.")
      .def(py::init([](py::list layers, std::optional<Eigen::VectorXd> input_offset,
                       std::optional<Eigen::VectorXd> input_scale, std::optional<Eigen::VectorXd> output_scale,
                       bool odd) {
             return Mlp(layers_from_python(layers), input_offset.value_or(Eigen::VectorXd()),
                        input_scale.value_or(Eigen::VectorXd()), output_scale.value_or(Eigen::VectorXd()), odd);
           }),
           py::arg("layers"), py::arg("input_offset") = py::none(), py::arg("input_scale") = py::none(),
           py::arg("output_scale") = py::none(), py::arg("odd") = false,
           "layers: list of dicts {weight (out, in), bias (out,), activation, [norm_gain, norm_bias, norm_eps]}.")
      .def_property_readonly("input_dim", &Mlp::input_dim)
      .def_property_readonly("output_dim", &Mlp::output_dim)
      .def_property_readonly("odd", &Mlp::odd, "True when forward(x) = (f(x) - f(-x)) / 2")
      .def_property_readonly("activations", [](const Mlp& net) {
        std::vector<std::string> names;
        for (const auto& L : net.layers()) names.emplace_back(activation_name(L.activation));
        return names;
      })
      .def("forward",
           [](const Mlp& net, DoubleArray x) {
             const bool single = x.ndim() == 1;
             if (!(single || x.ndim() == 2) || x.shape(x.ndim() - 1) != net.input_dim()) {
               throw py::value_error("input must have shape (" + std::to_string(net.input_dim()) + ",) or (n, " +
                                     std::to_string(net.input_dim()) + ")");
             }
             const py::ssize_t n = single ? 1 : x.shape(0);
             py::array_t<double> out({n, static_cast<py::ssize_t>(net.output_dim())});
             for (py::ssize_t i = 0; i < n; ++i) {
               net.forward(x.data() + i * net.input_dim(), out.mutable_data() + i * net.output_dim());
             }
             if (single) return py::array_t<double>(net.output_dim(), out.data());
             return out;
           },
           py::arg("x"));

  m.def("load_mlp", &load_mlp, py::arg("path"), "Read an actor file (format: include/pendulum/learning/mlp_file.hpp).");
  m.def("save_mlp", &save_mlp, py::arg("path"), py::arg("mlp"), "Write an actor file atomically.");

  // ---- Closed-loop simulation -------------------------------------------------------
  const char* sim_doc =
      "Run a trajectory in C++; returns a dict of float64 arrays (t, theta, omega, action, tau_nc, tau, cop, "
      "com, reward) and 'terminated'. The initial state is drawn from the reset distribution with `seed` "
      "(then overridden by theta0/omega0), and the noise continues that stream unless `xi` is given.";
  m.def("simulate_actions",
        [](const Params& p, py::handle actions, std::uint64_t seed, py::object xi, py::object theta0,
           py::object omega0, bool stop_on_fall) {
          DoubleArray a = checked_vector(actions, -1, "actions");
          ActionSequencePolicy policy{a.data(), static_cast<std::size_t>(a.shape(0))};
          return run_simulation(p, policy, static_cast<int>(a.shape(0)), seed, xi, theta0, omega0, stop_on_fall);
        },
        py::arg("params"), py::arg("actions"), py::arg("seed") = 0, py::arg("xi") = py::none(),
        py::arg("theta0") = py::none(), py::arg("omega0") = py::none(), py::arg("stop_on_fall") = true, sim_doc);
  m.def("simulate_mlp",
        [](const Params& p, const Mlp& net, int n_steps, std::uint64_t seed, py::object xi, py::object theta0,
           py::object omega0, bool stop_on_fall) {
          if (net.input_dim() != p.observation_dim()) {
            throw py::value_error("policy takes " + std::to_string(net.input_dim()) +
                                  " inputs but the observation has " + std::to_string(p.observation_dim()));
          }
          Mlp local = net;  // private workspace: the GIL is released while it runs
          return run_simulation(p, MlpPolicy{&local}, n_steps, seed, xi, theta0, omega0, stop_on_fall);
        },
        py::arg("params"), py::arg("mlp"), py::arg("n_steps"), py::arg("seed") = 0, py::arg("xi") = py::none(),
        py::arg("theta0") = py::none(), py::arg("omega0") = py::none(), py::arg("stop_on_fall") = true, sim_doc);
  m.def("simulate_linear",
        [](const Params& p, double kp, double kd, int n_steps, std::uint64_t seed, py::object xi, py::object theta0,
           py::object omega0, bool stop_on_fall) {
          if (!std::isfinite(kp) || !std::isfinite(kd)) throw py::value_error("kp and kd must be finite");
          return run_simulation(p, LinearFeedbackPolicy{kp, kd, p.tau_max}, n_steps, seed, xi, theta0, omega0,
                                stop_on_fall);
        },
        py::arg("params"), py::arg("kp"), py::arg("kd"), py::arg("n_steps"), py::arg("seed") = 0,
        py::arg("xi") = py::none(), py::arg("theta0") = py::none(), py::arg("omega0") = py::none(),
        py::arg("stop_on_fall") = true, sim_doc);
}
