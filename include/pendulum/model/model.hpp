// One stance model: validated parameters with their derived constants, and the step
// that advances a State (spec model.md, all sections). Environment, BatchEnvironment and
// simulate() share this step, so all three compute the same numbers.
//
// Sizes: an action is action_dim() values, an observation observation_dim(), and a step
// takes noise_dim() standard-normal draws, in the spec's order: xi (motor noise), then
// zeta (slow disturbance, when c_slow > 0), then eta_1, eta_2 (sensory noise on the next
// observation, each when its amplitude is > 0). A reset draws theta_0, omega_0 (uniform),
// then z(-1), eta_1, eta_2 where they are on, then the tremor's phase phi_0 (uniform) where it is on. A term whose amplitude is zero draws nothing,
// so the thesis's model keeps its random stream.
//
// With the ML axis (Params::ml_axis) the model is two of these one-axis models,
// AP and ML (Params::ml_params), composed: action [a_AP, a_ML], observation [AP's, ML's], the
// noise draws AP's then ML's (a reset draws AP's then ML's too), reward the sum, termination when
// either axis falls. Without it the model is the one-axis model, the same code path.
#pragma once

#include <array>
#include <cmath>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>

#include "pendulum/model/axis.hpp"
#include "pendulum/model/disturbance.hpp"
#include "pendulum/model/dynamics.hpp"
#include "pendulum/model/params.hpp"
#include "pendulum/model/sensor.hpp"
#include "pendulum/model/signals.hpp"
#include "pendulum/model/state.hpp"
#include "pendulum/model/torque.hpp"
#include "pendulum/model/tremor.hpp"
#include "pendulum/rng.hpp"

namespace pendulum {

// What one step produced on one axis.
struct AxisOutcome {
  double tau_nc = 0.0;       // controller torque over the step, N m
  double tau = 0.0;          // applied (noisy, filtered) torque over the step, N m
  double disturbance = 0.0;  // slow disturbance z(t) inside tau_noisy, N m
  double tremor = 0.0;       // rest-tremor torque inside tau_noisy, N m (an AP term: 0 on the ML axis)
  double cop = 0.0;          // centre of pressure at the step's start, m
  double com = 0.0;          // centre of mass at the step's start, m
};

// What one step produced, besides the new state.
struct StepOutcome {
  double reward;       // r(s_t, a_t), computed on the pre-step state (the sum over the axes)
  bool terminated;     // |theta| > theta_max on some axis after the step
  bool truncated;      // step count reached max_steps
  AxisOutcome axis[kMaxAxes] = {};  // per axis, AP first (0 on the axes the model lacks)
};

// The per-step signals of one axis, each with the number of axes it exists on (the tremor is an
// AP term). Their names and descriptions on the other axes follow axis.hpp's spelling rule.
struct AxisSignal {
  const char* name;
  double AxisOutcome::*member;
  const char* unit;
  const char* doc;
  int axes = kMaxAxes;
};
inline constexpr AxisSignal kAxisSignals[] = {
    {"tau_nc", &AxisOutcome::tau_nc, "N m", "controller torque over the step"},
    {"tau", &AxisOutcome::tau, "N m", "applied (noisy, filtered) torque over the step"},
    {"disturbance", &AxisOutcome::disturbance, "N m", "slow disturbance torque z(t) in the noisy torque"},
    {"tremor", &AxisOutcome::tremor, "N m", "rest-tremor torque in the noisy torque", 1},
    {"cop", &AxisOutcome::cop, "m", "centre of pressure at the step's start"},
    {"com", &AxisOutcome::com, "m", "centre of mass at the step's start"},
};
inline constexpr int kAxisSignalCount = static_cast<int>(std::size(kAxisSignals));

// One signal's value in a StepOutcome.
struct SignalValue {
  int axis;
  double AxisOutcome::*member;
  constexpr double operator()(const StepOutcome& o) const { return o.axis[axis].*member; }
};

inline constexpr auto kSignalTexts = spell_per_axis(kAxisSignals, NameRule::suffix, DocRule::adjective);

// Calls f(name, axis, value(const StepOutcome&), unit, description) for every per-step signal,
// axis by axis (AP's, then ML's): the one list that batch outputs, trajectories, the bindings'
// info dicts and Gymnasium derive from. A model leaves out the signals of the axes it lacks
// (axis >= Model::axes()).
template <class F>
constexpr void for_each_signal(F&& f) {
  for (int axis = 0; axis < kMaxAxes; ++axis) {
    for (int i = 0; i < kAxisSignalCount; ++i) {
      const AxisSignal& s = kAxisSignals[i];
      if (axis >= s.axes) continue;
      const SpelledText& text = kSignalTexts[i][axis];
      f(text.name.c_str(), axis, SignalValue{axis, s.member}, s.unit, text.doc.c_str());
    }
  }
}
inline constexpr int count_signals() {
  int n = 0;
  for_each_signal([&](const char*, int, SignalValue, const char*, const char*) { ++n; });
  return n;
}
inline constexpr int kSignalCount = count_signals();  // derived from the list, never kept by hand

// Position of a signal in for_each_signal's order; throws for an unknown name.
inline int signal_index(const std::string& name) {
  int i = 0, found = -1;
  for_each_signal([&](const char* n, int, SignalValue, const char*, const char*) {
    if (name == n) found = i;
    ++i;
  });
  if (found < 0) throw std::invalid_argument("unknown step signal '" + name + "'");
  return found;
}

class Model {
 public:
  explicit Model(const Params& p = {})
      : params_((validate(p), p)), dynamics_(p), torque_(p), slow_(p), sensor_(p), signals_(p), tremor_(p),
        ml_(p.ml_axis ? std::make_shared<const Model>(p.ml_params()) : nullptr) {}

  static constexpr int kMaxActionDim = 2;
  const Params& params() const { return params_; }
  const SensoryChannel& sensor() const { return sensor_; }
  // The ML axis's one-axis model, or null without it.
  const Model* ml() const { return ml_.get(); }
  bool has_ml() const { return ml_ != nullptr; }
  int axes() const { return ml_ ? 2 : 1; }
  int action_dim() const { return axes(); }
  int observation_dim() const { return sensor_.observation_dim() + (ml_ ? ml_->observation_dim() : 0); }
  int noise_dim() const { return axis_noise_dim() + (ml_ ? ml_->noise_dim() : 0); }

  // A state at rest in (theta, omega) with empty filter, disturbance and noise: the delay
  // lines sized and filled as after a reset there.
  // The ML axis (if any) is at rest upright.
  State state_at(double theta, double omega) const {
    State s;
    s.theta = theta;
    s.omega = omega;
    sensor_.prime(s);
    if (ml_) s.ml.assign(1, ml_->state_at(0.0, 0.0));
    return s;
  }

  // Moves s to (theta, omega) as if it had been reset there: the delay lines restart from it;
  // the filter, the disturbance and the drawn sensory noise stay.
  void place(State& s, double theta, double omega) const {
    s.theta = theta;
    s.omega = omega;
    sensor_.prime(s);
  }

  // Reset distribution: theta_0 ~ U(+-theta0_max), omega_0 ~ U(+-omega0_max), tau(-1) = 0,
  // z(-1) ~ N(0, c_slow^2), the sensory noise of the first observation, and phi_0 ~ U(0, 2 pi).
  State initial_state(Rng& rng) const {
    const double theta = rng.uniform(-params_.theta0_max, params_.theta0_max);
    const double omega = rng.uniform(-params_.omega0_max, params_.omega0_max);
    State s = state_at(theta, omega);
    if (slow_.on()) s.disturbance = slow_.stationary(rng.normal());
    double eta[2];
    for (int i = 0; i < sensor_.noise_draws(); ++i) eta[i] = rng.normal();
    sensor_.start(s, eta);
    if (tremor_.on()) s.tremor_phase = rng.uniform(0.0, 2.0 * kPi);
    if (ml_) s.ml.assign(1, ml_->initial_state(rng));  // then the ML axis's draws
    return s;
  }

  // Writes observation_dim() values (see SensoryChannel): the AP axis's, then the ML axis's.
  void observe(const State& s, double* out) const {
    sensor_.observe(s, out);
    if (ml_) ml_->observe(s.ml[0], out + sensor_.observation_dim());
  }

  // Writes noise_dim() standard-normal draws for one step, in the spec's order.
  void draw_noise(Rng& rng, double* noise) const {
    for (int i = 0, n = noise_dim(); i < n; ++i) noise[i] = rng.normal();
  }

  static void check_action(double action) {
    if (!std::isfinite(action)) throw std::invalid_argument("action must be finite, got " + std::to_string(action));
  }
  // States made elsewhere (bindings, checkpoints) must carry delay lines of this model's size.
  void check_state(const State& s) const {
    sensor_.check(s);
    if (s.ml.size() != (ml_ ? 1u : 0u)) {
      throw std::invalid_argument(std::string("state ") + (ml_ ? "lacks the ML axis this model has" :
                                  "has an ML axis this model lacks") + " (make states with Model::initial_state "
                                  "or Model::state_at)");
    }
    if (ml_) ml_->check_state(s.ml[0]);
  }

  // Advance s by one step under action[0 .. action_dim()) with noise[0 .. noise_dim()).
  StepOutcome step(State& s, const double* action, const double* noise) const {
    if (!ml_) return step_axis(s, action, noise);
    check_action(action[0]);
    check_action(action[1]);
    StepOutcome out = step_axis(s, action, noise);
    const StepOutcome ml = ml_->step_axis(s.ml[0], action + 1, noise + axis_noise_dim());
    out.reward += ml.reward;
    out.axis[1] = ml.axis[0];
    out.terminated = out.terminated || ml.terminated;
    return out;
  }
  // One action and one draw: the thesis's model (noise_dim() == 1).
  StepOutcome step(State& s, double action, double xi) const {
    if (noise_dim() != 1) {
      throw std::invalid_argument("this model takes " + std::to_string(noise_dim()) + " draws per step, not one");
    }
    return step(s, &action, &xi);
  }

 private:
  int axis_noise_dim() const { return 1 + (slow_.on() ? 1 : 0) + sensor_.noise_draws(); }

  // The one-axis step (the model without the ML axis): action[0], noise[0 .. axis_noise_dim()).
  StepOutcome step_axis(State& s, const double* action, const double* noise) const {
    check_action(action[0]);
    const double a = TorqueChannel::clip_action(action[0]);
    StepOutcome out;
    AxisOutcome& ax = out.axis[0];
    out.reward = -(params_.w_theta * s.theta * s.theta + params_.w_omega * s.omega * s.omega +
                   params_.w_tau * a * a);
    if (params_.w_rate > 0.0) out.reward -= params_.w_rate * (a - s.action_prev) * (a - s.action_prev);
    s.action_prev = a;
    ax.tau_nc = torque_.controller_torque(a);
    int k = 1;
    if (slow_.on()) s.disturbance = ax.disturbance = slow_.next(s.disturbance, noise[k++]);
    if (tremor_.on()) {
      ax.tremor = tremor_.torque(s.tremor_phase);
      s.tremor_phase = tremor_.advance(s.tremor_phase);
    }
    const double tau_noisy = slow_.on() || tremor_.on()
                                 ? torque_.noisy_torque(ax.tau_nc, noise[0], ax.disturbance + ax.tremor)
                                 : torque_.noisy_torque(ax.tau_nc, noise[0]);  // the thesis's sum, term for term
    ax.tau = torque_.applied_torque(tau_noisy, s.activation, s.tau);
    ax.cop = signals_.cop(s.theta, s.omega, ax.tau);
    ax.com = signals_.com(s.theta);
    sensor_.record(s, a);
    dynamics_.rk4_step(s.theta, s.omega, ax.tau, params_.dt);
    sensor_.draw(s, noise + k);
    s.tau = ax.tau;
    s.step += 1;
    out.terminated = std::abs(s.theta) > params_.theta_max;
    out.truncated = s.step >= params_.max_steps;
    return out;
  }

  Params params_;
  Dynamics dynamics_;
  TorqueChannel torque_;
  SlowDisturbance slow_;
  SensoryChannel sensor_;
  SwaySignals signals_;
  Tremor tremor_;
  std::shared_ptr<const Model> ml_;  // the ML axis (immutable, so copies of this model share it)
};

}  // namespace pendulum
