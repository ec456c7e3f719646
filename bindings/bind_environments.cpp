// Environment and BatchEnvironment; their info dicts come from for_each_signal.
#include <pybind11/stl.h>

#include "common.hpp"
#include "pendulum/batch_environment.hpp"
#include "pendulum/environment.hpp"

namespace pendulum_bindings {

using namespace pendulum;

namespace {

py::array_t<double> observation_array(const Observation& o) {
  return py::array_t<double>(static_cast<py::ssize_t>(o.size()), o.data());
}

// The signals of for_each_signal on the model's axes.
py::dict step_info(const StepOutcome& r, int axes) {
  py::dict info;
  for_each_signal([&](const char* name, int axis, SignalValue value, const char*, const char*) {
    if (axis < axes) info[name] = value(r);
  });
  return info;
}

}  // namespace

void bind_environments(py::module_& m) {
  m.def("signal_fields", [] {
    py::list out;
    for_each_signal([&](const char* name, int axis, SignalValue, const char* unit, const char* doc) {
      out.append(py::make_tuple(name, unit, doc, axis));
    });
    return out;
  }, "[(name, unit, description, axis)] of every per-step signal, in order: the keys of a step's info (a model "
     "gives those of axis < Params.axes; axis 0 is AP, 1 ML).");

  py::class_<Environment>(m, "Environment", "One stance environment with its own seeded noise stream.")
      .def(py::init<const Params&, std::uint64_t>(), py::arg("params") = Params(), py::arg("seed") = 0)
      .def_property_readonly("params", &Environment::params)
      .def_property_readonly("observation_dim", [](const Environment& e) { return e.model().observation_dim(); })
      .def_property_readonly("noise_dim", [](const Environment& e) { return e.model().noise_dim(); },
                             "standard-normal draws per step: xi [, zeta] [, eta_1] [, eta_2], then the ML axis's")
      .def_property_readonly("action_dim", [](const Environment& e) { return e.model().action_dim(); },
                             "actions per step: AP [, ML]")
      .def_property("state", &Environment::state, &Environment::set_state)
      .def("state_at", [](const Environment& e, double theta, double omega) { return e.model().state_at(theta, omega); },
           py::arg("theta"), py::arg("omega"), "A state at (theta, omega) whose delay lines fit this model.")
      .def("place", [](Environment& e, double theta, double omega) { return observation_array(e.place(theta, omega)); },
           py::arg("theta"), py::arg("omega"),
           "Move the body to (theta, omega) as if reset there: the delay lines restart from it, the drawn "
           "noise stays. Returns the observation.")
      .def("observation", [](const Environment& e) { return observation_array(e.observation()); })
      .def("reset",
           [](Environment& e, py::object seed) {
             return observation_array(seed.is_none() ? e.reset() : e.reset(seed.cast<std::uint64_t>()));
           },
           py::arg("seed") = py::none(),
           "Draw a new initial state; with a seed, reseed the stream first. Returns the observation.")
      .def("step",
           [](Environment& e, py::handle action, py::object xi) {
             const DoubleArray a = checked_values(action, e.model().action_dim(), "action");
             const StepResult* r;
             if (xi.is_none()) {
               r = &e.step(a.data());
             } else {
               const DoubleArray noise = checked_values(xi, e.model().noise_dim(), "xi");
               r = &e.step(a.data(), noise.data());
             }
             return py::make_tuple(observation_array(r->observation), r->outcome.reward, r->outcome.terminated,
                                   r->outcome.truncated, step_info(r->outcome, e.model().axes()));
           },
           py::arg("action"), py::arg("xi") = py::none(),
           "Returns (obs, reward, terminated, truncated, info{signal_fields()}). xi replaces the stream's "
           "noise_dim standard-normal draws for this step (a scalar for the thesis's model).");

  py::class_<BatchEnvironment>(m, "BatchEnvironment",
                               "N independent environments stepped by one call; environment i after "
                               "reset(seed) follows Environment(params, seed + i).")
      .def(py::init<const Params&, int, std::uint64_t, bool>(), py::arg("params") = Params(),
           py::arg("num_envs") = 1, py::arg("seed") = 0, py::arg("autoreset") = true)
      .def_property_readonly("num_envs", &BatchEnvironment::size)
      .def_property_readonly("observation_dim", &BatchEnvironment::observation_dim)
      .def_property_readonly("action_dim", &BatchEnvironment::action_dim)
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
               b.reset();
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
             const DoubleArray a = checked_matrix(actions, n, b.action_dim(), "actions");
             py::array_t<double> obs({n, d}), final_obs({n, d}), reward(n);
             py::array_t<bool> terminated(n), truncated(n);
             std::vector<py::array_t<double>> signals;
             BatchStepOutput out;
             out.observation = obs.mutable_data();
             out.final_observation = final_obs.mutable_data();
             out.reward = reward.mutable_data();
             out.terminated = reinterpret_cast<std::uint8_t*>(terminated.mutable_data());
             out.truncated = reinterpret_cast<std::uint8_t*>(truncated.mutable_data());
             const int axes = b.model().axes();
             int k = 0;
             for_each_signal([&](const char*, int axis, SignalValue, const char*, const char*) {
               signals.emplace_back(axis < axes ? n : 0);
               if (axis < axes) out.signals[k] = signals.back().mutable_data();
               ++k;
             });
             {
               py::gil_scoped_release release;
               b.step(a.data(), out);
             }
             py::dict info;
             info["final_observation"] = final_obs;
             k = 0;
             for_each_signal([&](const char* name, int axis, SignalValue, const char*, const char*) {
               if (axis < axes) info[name] = signals[k];
               ++k;
             });
             return py::make_tuple(obs, reward, terminated, truncated, info);
           },
           py::arg("actions"),
           "actions (n,) or (n, action_dim) -> (obs (n, d), reward (n,), terminated (n,), truncated (n,), info). With "
           "autoreset, obs of a finished environment is its reset observation and "
           "info['final_observation'] its last one; the other info keys are signal_fields(), (n,) each.");
}

}  // namespace pendulum_bindings
