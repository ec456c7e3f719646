// Controllers that map an observation to an action in [-1, 1] (before clipping).
// Each is a callable: double operator()(const double* obs, int step).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "pendulum/learning/mlp.hpp"

namespace pendulum {

// Proportional-derivative feedback on the lean: tau_nc = -kp*theta - kd*omega.
struct LinearFeedbackPolicy {
  double kp;       // N m/rad
  double kd;       // N m s/rad
  double tau_max;  // N m, converts torque to action

  double operator()(const double* obs, int /*step*/) const { return (-kp * obs[0] - kd * obs[1]) / tau_max; }
};

// A fixed open-loop action sequence: action[step].
struct ActionSequencePolicy {
  const double* actions;
  std::size_t count;

  double operator()(const double* /*obs*/, int step) const {
    if (static_cast<std::size_t>(step) >= count) throw std::out_of_range("action sequence exhausted");
    return actions[step];
  }
};

// A trained actor (first output of the MLP).
struct MlpPolicy {
  const Mlp* mlp;
  double operator()(const double* obs, int /*step*/) const { return mlp->forward_scalar(obs); }
};

}  // namespace pendulum
