// Mutable state of one environment (the "data" half of the model/state split), spec
// model.md. The delay lines are sized by the Model (Model::initial_state, Model::state_at).
#pragma once

#include <vector>

namespace pendulum {

struct State {
  double theta = 0.0;        // lean angle from vertical, rad, positive forward
  double omega = 0.0;        // angular velocity, rad/s
  double tau = 0.0;          // filter state: applied torque of the previous step tau(t-1), N m
  double activation = 0.0;   // the twitch's first stage u(t-1), N m (0 with a first-order muscle)
  double disturbance = 0.0;  // slow disturbance of the previous step z(t-1), N m
  double eta_theta = 0.0;    // sensory noise draw on the present observation's lean, standard units
  double eta_omega = 0.0;    // sensory noise draw on the present observation's velocity, standard units
  double tremor_phase = 0.0; // phase phi(t) of the rest tremor at the present step, rad in [0, 2 pi)
  double action_prev = 0.0;  // the previous step's clipped action a(t-1), 0 at a reset (the reward's rate term)
  int step = 0;              // steps since reset
  int head = 0;              // delay-line slot of the oldest entry, theta(t-d), [0, d)
  std::vector<double> seen;     // delay line [d * 2]: (theta, omega) of steps t-d .. t-1, ring from head
  std::vector<double> actions;  // efference copy [d]: clipped actions a(t-d) .. a(t-1), ring from head
  std::vector<State> ml;        // the medio-lateral axis's own state (members as above): one entry when
                                // the model has the ML axis (Params::ml_axis), none otherwise
};

// Calls f(name, member pointer, unit) for every member of State, in declaration order: the
// one list that checkpoints and the bindings walk.
template <class F>
void for_each_state(F&& f) {
  f("theta", &State::theta, "rad");
  f("omega", &State::omega, "rad/s");
  f("tau", &State::tau, "N m");
  f("activation", &State::activation, "N m");
  f("disturbance", &State::disturbance, "N m");
  f("eta_theta", &State::eta_theta, "1");
  f("eta_omega", &State::eta_omega, "1");
  f("tremor_phase", &State::tremor_phase, "rad");
  f("action_prev", &State::action_prev, "1");
  f("step", &State::step, "steps");
  f("head", &State::head, "slot");
  f("seen", &State::seen, "rad, rad/s");
  f("actions", &State::actions, "1");
  f("ml", &State::ml, "State");
}

}  // namespace pendulum
