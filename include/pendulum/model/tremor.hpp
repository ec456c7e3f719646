// The rest-tremor torque of Parkinson's disease:
//   tau_tremor(t) = A sin(phi(t)),   phi(t) = phi_0 + 2 pi f t,   phi_0 ~ U(0, 2 pi) at reset
// added to the noisy torque before the muscle filter, as the tremor is a central oscillation
// that drives the muscles (4-6 Hz in Parkinson's disease, Jankovic 2008).
#pragma once

#include <cmath>

#include "pendulum/model/params.hpp"

namespace pendulum {

struct Tremor {
  double amplitude;   // A, N m
  double phase_step;  // 2 pi f dt, rad per step

  explicit Tremor(const Params& p)
      : amplitude(p.tremor_amplitude), phase_step(2.0 * kPi * p.tremor_frequency * p.dt) {}

  bool on() const { return amplitude > 0.0; }
  // Tremor torque at phase phi, N m.
  double torque(double phase) const { return amplitude * std::sin(phase); }
  // The next step's phase, kept in [0, 2 pi) so that long runs lose no precision, rad.
  double advance(double phase) const {
    const double next = phase + phase_step;
    return next >= 2.0 * kPi ? next - 2.0 * kPi : next;
  }
};

}  // namespace pendulum
