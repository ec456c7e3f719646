// The torque channel, spec model.md "Controller torque, noise and filter":
//   tau_nc    = tau_max * clip(a, -1, 1)
//   tau_noisy = tau_nc + c * xi,                 xi ~ N(0, 1)
//   tau(t)    = lambda * tau_noisy + (1 - lambda) * tau(t-1)
#pragma once

#include <algorithm>

#include "pendulum/model/params.hpp"

namespace pendulum {

struct TorqueChannel {
  double tau_max;          // N m
  double noise_amplitude;  // c, N m
  double filter_factor;    // lambda

  explicit TorqueChannel(const Params& p)
      : tau_max(p.tau_max), noise_amplitude(p.noise_amplitude), filter_factor(p.filter_factor) {}

  static double clip_action(double a) { return std::clamp(a, -1.0, 1.0); }

  // Controller torque for a clipped action, N m.
  double controller_torque(double clipped_action) const { return tau_max * clipped_action; }

  // Applied (filtered) torque, N m, from tau_nc, the standard-normal draw xi and tau(t-1).
  double applied_torque(double tau_nc, double xi, double tau_prev) const {
    const double tau_noisy = tau_nc + noise_amplitude * xi;
    return filter_factor * tau_noisy + (1.0 - filter_factor) * tau_prev;
  }
};

}  // namespace pendulum
