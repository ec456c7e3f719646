// One stance model: validated parameters with their derived constants, and the step
// that advances a State (spec model.md, all sections). Environment, BatchEnvironment and
// simulate() share this step, so all three compute the same numbers.
#pragma once

#include <cmath>
#include <stdexcept>

#include "pendulum/model/dynamics.hpp"
#include "pendulum/model/params.hpp"
#include "pendulum/rng.hpp"
#include "pendulum/model/signals.hpp"
#include "pendulum/model/state.hpp"
#include "pendulum/model/torque.hpp"

namespace pendulum {

// What one step produced, besides the new state.
struct StepOutcome {
  double reward;    // r(s_t, a_t), computed on the pre-step state
  double tau_nc;    // controller torque over the step, N m
  double tau;       // applied (noisy, filtered) torque over the step, N m
  double cop;       // centre of pressure at the step's start, m
  double com;       // centre of mass at the step's start, m
  bool terminated;  // |theta| > theta_max after the step
  bool truncated;   // step count reached max_steps
};

class Model {
 public:
  explicit Model(const Params& p = {})
      : params_((validate(p), p)), dynamics_(p), torque_(p), signals_(p) {}

  const Params& params() const { return params_; }
  const Dynamics& dynamics() const { return dynamics_; }
  const TorqueChannel& torque() const { return torque_; }
  const SwaySignals& signals() const { return signals_; }
  int observation_dim() const { return params_.observation_dim(); }

  // Reset distribution: theta_0 ~ U(+-theta0_max), omega_0 ~ U(+-omega0_max), tau(-1) = 0.
  State initial_state(Rng& rng) const {
    State s;
    s.theta = rng.uniform(-params_.theta0_max, params_.theta0_max);
    s.omega = rng.uniform(-params_.omega0_max, params_.omega0_max);
    return s;
  }

  // Writes observation_dim() values: theta (rad), omega (rad/s) [, tau(t-1) (N m)].
  void observe(const State& s, double* out) const {
    out[0] = s.theta;
    out[1] = s.omega;
    if (params_.observe_torque) out[2] = s.tau;
  }

  static void check_action(double action) {
    if (!std::isfinite(action)) throw std::invalid_argument("action must be finite, got " + std::to_string(action));
  }

  // Advance s by one step under action a with the standard-normal draw xi.
  StepOutcome step(State& s, double action, double xi) const {
    check_action(action);
    const double a = TorqueChannel::clip_action(action);
    StepOutcome out;
    out.reward = -(params_.w_theta * s.theta * s.theta + params_.w_omega * s.omega * s.omega +
                   params_.w_tau * a * a);
    out.tau_nc = torque_.controller_torque(a);
    out.tau = torque_.applied_torque(out.tau_nc, xi, s.tau);
    out.cop = signals_.cop(s.theta, s.omega, out.tau);
    out.com = signals_.com(s.theta);
    dynamics_.rk4_step(s.theta, s.omega, out.tau, params_.dt);
    s.tau = out.tau;
    s.step += 1;
    out.terminated = std::abs(s.theta) > params_.theta_max;
    out.truncated = s.step >= params_.max_steps;
    return out;
  }

 private:
  Params params_;
  Dynamics dynamics_;
  TorqueChannel torque_;
  SwaySignals signals_;
};

}  // namespace pendulum
