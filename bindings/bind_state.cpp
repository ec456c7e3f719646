// State: every member from for_each_state.
#include <pybind11/stl.h>

#include "common.hpp"
#include "pendulum/model/state.hpp"

namespace pendulum_bindings {

using namespace pendulum;

void bind_state(py::module_& m) {
  auto state = py::class_<State>(m, "State",
                                 "Mutable state of one environment. Make one that fits a model with "
                                 "Environment.state_at or take it from an environment.");
  state.def(py::init<>());
  for_each_state([&](const char* name, auto member, const char* unit) {
    state.def_readwrite(name, member, unit);
  });
  state.def("__repr__", [](const State& s) {
    return "State(theta=" + std::to_string(s.theta) + ", omega=" + std::to_string(s.omega) +
           ", tau=" + std::to_string(s.tau) + ", disturbance=" + std::to_string(s.disturbance) +
           ", step=" + std::to_string(s.step) + ", delay=" + std::to_string(s.seen.size() / 2) + ")";
  });
  m.def("state_fields", [] {
    py::list out;
    for_each_state([&](const char* name, auto, const char* unit) { out.append(py::make_tuple(name, unit)); });
    return out;
  }, "[(name, unit)] of every State member, in order.");
}

}  // namespace pendulum_bindings
