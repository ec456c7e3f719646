// What the controller sees, spec model.md "Sensory feedback and slow disturbance":
//   y(t) = [g_theta (theta(t - d) + s_theta * eta_1), g_omega (omega(t - d) + s_omega * eta_2)],   d = round(delay / dt)
// where s_theta, s_omega are the non-visual channel's noise (on foam with the foam's added in
// variance, Params::nonvisual_noise) fused with the visual channel's by
// inverse variance while the eyes are open (Params::seen_noise; the optimal combination of two
// independent unbiased cues, this project's choice of fusion rule), and g = 1 with the eyes open,
// g = eyes_closed_weight_* with them closed: the weight left to the non-visual channel when
// vision's is only partly reassigned (the idea of Peterka 2002's reweighting; its weights come
// from perturbation responses, not from this rule). With a correlation time T_s
// the noise is coloured, a slowly drifting estimate with the same SD:
//   eta(t) = r eta(t-1) + sqrt(1 - r^2) zeta(t),  r = exp(-dt / T_s),  eta stationary at reset,
// with the reset state seen until d steps have passed, and, as options, the previous applied
// torque tau(t-1) and the efference copy a(t-d) .. a(t-1) appended. tau(t-1) is the muscle's
// own state, not a sensed one, so it is not delayed: with a delay it tells the controller
// about the present motor noise and disturbance, and is off by default.
//
// Vision later than the other channel (visual_extra_delay, e steps; that vision is the slower loop
// is this project's assumption, docs/model.md): the fused estimate is the same inverse-variance
// mean of the two cues, each of its own time,
//   y_theta = (1 - w) theta(t - d) + w theta(t - d - e) + s_theta * eta_1,   w = s_p^2 / (s_p^2 + s_v^2)
// (likewise omega), where s_p, s_v are the two channels' SDs; the fused noise has the same law as
// the weighted sum of the two channels' independent noises, so it is still one draw.
#pragma once

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include "pendulum/model/params.hpp"
#include "pendulum/model/state.hpp"

namespace pendulum {

struct SensoryChannel {
  int delay;             // d, steps
  int visual_lag;        // e, vision's steps beyond d (0 without vision or with the eyes closed)
  int line;              // length of the delay lines, d + e, steps
  double visual_weight_theta;  // w of the later, visual lean, dimensionless (0 when e = 0)
  double visual_weight_omega;  // w of the visual angular velocity, dimensionless
  double noise_theta;    // s_theta, rad
  double noise_omega;    // s_omega, rad/s
  double correlation;    // r of the coloured noise, dimensionless (0 = white)
  double innovation;     // sqrt(1 - r^2), dimensionless
  double weight_theta;   // g_theta, dimensionless
  double weight_omega;   // g_omega, dimensionless
  bool observe_torque;
  bool observe_efference;
  int dim;               // values per observation (Params::axis_observation_dim)

  explicit SensoryChannel(const Params& p)
      : delay(p.delay_steps()),
        visual_lag(p.visual_extra_delay_steps()),
        line(delay + visual_lag),
        visual_weight_theta(visual_lag > 0 ? weight_of_later(p.nonvisual_noise_theta(), p.visual_noise_theta) : 0.0),
        visual_weight_omega(visual_lag > 0 ? weight_of_later(p.nonvisual_noise_omega(), p.visual_noise_omega) : 0.0),
        noise_theta(p.seen_noise_theta()),
        noise_omega(p.seen_noise_omega()),
        correlation(p.sensory_noise_time_constant > 0.0 ? std::exp(-p.dt / p.sensory_noise_time_constant) : 0.0),
        innovation(std::sqrt(1.0 - correlation * correlation)),
        weight_theta(p.eyes_closed ? p.eyes_closed_weight_theta : 1.0),
        weight_omega(p.eyes_closed ? p.eyes_closed_weight_omega : 1.0),
        observe_torque(p.observe_torque),
        observe_efference(p.observe_efference),
        dim(p.axis_observation_dim()) {}

  int observation_dim() const { return dim; }

  // Sizes the delay lines of s and fills them with its present state and zero actions: what
  // the controller sees right after a reset.
  void prime(State& s) const {
    s.head = 0;
    s.seen.assign(2 * static_cast<std::size_t>(line), 0.0);
    for (int i = 0; i < line; ++i) s.seen[2 * i] = s.theta, s.seen[2 * i + 1] = s.omega;
    s.actions.assign(observe_efference ? static_cast<std::size_t>(line) : 0, 0.0);
  }

  void check(const State& s) const {
    const std::size_t n = static_cast<std::size_t>(line);
    if (s.seen.size() != 2 * n || s.actions.size() != (observe_efference ? n : 0) || s.head < 0 ||
        (line > 0 && s.head >= line)) {
      throw std::invalid_argument("state's delay lines do not fit a sensory delay of " + std::to_string(line) +
                                  " steps (make states with Model::initial_state or Model::state_at)");
    }
  }

  // Writes observation_dim() values, in the order of pendulum::for_each_observation_entry.
  void observe(const State& s, double* out) const {
    if (delay == 0) {
      out[0] = s.theta;
      out[1] = s.omega;
    } else {
      const int at = slot(s, delay);
      out[0] = s.seen[2 * at];
      out[1] = s.seen[2 * at + 1];
    }
    if (visual_lag > 0) {  // the oldest entry, t - d - e, is vision's
      out[0] += visual_weight_theta * (s.seen[2 * s.head] - out[0]);
      out[1] += visual_weight_omega * (s.seen[2 * s.head + 1] - out[1]);
    }
    if (noise_theta > 0.0) out[0] += noise_theta * s.eta_theta;
    if (noise_omega > 0.0) out[1] += noise_omega * s.eta_omega;
    out[0] *= weight_theta;  // exact for g = 1
    out[1] *= weight_omega;
    int k = 2;
    if (observe_torque) out[k++] = s.tau;
    if (observe_efference) {
      for (int lag = delay; lag >= 1; --lag) out[k++] = s.actions[slot(s, lag)];
    }
  }

  // Before the step from t: the pre-step state and clipped action enter the delay lines,
  // replacing those of t - d - e.
  void record(State& s, double clipped_action) const {
    if (line == 0) return;
    s.seen[2 * s.head] = s.theta;
    s.seen[2 * s.head + 1] = s.omega;
    if (observe_efference) s.actions[s.head] = clipped_action;
    s.head = s.head + 1 == line ? 0 : s.head + 1;
  }

  // Number of standard-normal draws per observation: one per noisy component.
  int noise_draws() const { return (noise_theta > 0.0 ? 1 : 0) + (noise_omega > 0.0 ? 1 : 0); }
  // Takes the draws for the next observation from noise[0 .. noise_draws()).
  void draw(State& s, const double* noise) const {
    int k = 0;
    if (noise_theta > 0.0) s.eta_theta = next(s.eta_theta, noise[k++]);
    if (noise_omega > 0.0) s.eta_omega = next(s.eta_omega, noise[k++]);
  }
  // The reset's draws: the stationary law N(0, 1) itself.
  void start(State& s, const double* noise) const {
    int k = 0;
    if (noise_theta > 0.0) s.eta_theta = noise[k++];
    if (noise_omega > 0.0) s.eta_omega = noise[k++];
  }

 private:
  // Slot of the entry of step t - lag (1 <= lag <= line): the oldest, t - line, is at head.
  int slot(const State& s, int lag) const {
    const int i = s.head + line - lag;
    return i >= line ? i - line : i;
  }
  // Inverse-variance weight of the second of two cues with SDs s and s_later.
  static double weight_of_later(double s, double s_later) {
    return s_later > 0.0 ? s * s / (s * s + s_later * s_later) : 0.0;
  }
  double next(double eta_prev, double zeta) const {
    return correlation == 0.0 ? zeta : correlation * eta_prev + innovation * zeta;
  }
};

}  // namespace pendulum
