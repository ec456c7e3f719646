// Sway signals, spec model.md "Signals for sway analysis":
//   com = l * sin(theta)
//   cop = -(tau - b*omega - k*theta) / (m*g)
// Both in m, positive in the direction of positive theta.
#pragma once

#include <cmath>

#include "pendulum/model/params.hpp"

namespace pendulum {

struct SwaySignals {
  double length;     // l, m
  double weight;     // m*g, N
  double damping;    // b, N m s/rad
  double stiffness;  // k, N m/rad

  explicit SwaySignals(const Params& p)
      : length(p.length), weight(p.mass * p.gravity), damping(p.damping), stiffness(p.stiffness) {}

  double com(double theta) const { return length * std::sin(theta); }
  double cop(double theta, double omega, double tau) const {
    return -(tau - damping * omega - stiffness * theta) / weight;
  }
};

}  // namespace pendulum
