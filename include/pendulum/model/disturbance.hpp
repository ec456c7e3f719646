// The slow disturbance torque, spec model.md "Sensory feedback and slow disturbance":
//   z(t) = r * z(t-1) + c_slow * sqrt(1 - r^2) * zeta(t),   r = exp(-dt / T_slow),  zeta ~ N(0, 1)
// a first-order autoregression whose stationary law is N(0, c_slow^2), with autocorrelation
// r^k = exp(-k dt / T_slow) at lag k. At reset z is drawn from the stationary law.
#pragma once

#include <cmath>

#include "pendulum/model/params.hpp"

namespace pendulum {

struct SlowDisturbance {
  double amplitude;    // c_slow, N m
  double correlation;  // r, dimensionless
  double innovation;   // c_slow * sqrt(1 - r^2), N m

  explicit SlowDisturbance(const Params& p)
      : amplitude(p.slow_disturbance),
        correlation(std::exp(-p.dt / p.slow_time_constant)),
        innovation(p.slow_disturbance * std::sqrt(1.0 - correlation * correlation)) {}

  bool on() const { return amplitude > 0.0; }
  // z(t) from z(t-1) and the draw zeta(t), N m.
  double next(double z_prev, double zeta) const { return correlation * z_prev + innovation * zeta; }
  // A stationary draw z(-1) from the standard-normal draw zeta, N m.
  double stationary(double zeta) const { return amplitude * zeta; }
};

}  // namespace pendulum
