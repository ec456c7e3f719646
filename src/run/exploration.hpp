// Exploration noise in action units, one process per action (AP first, then ML): Gaussian,
// or Ornstein-Uhlenbeck  x += theta (0 - x) dt + sigma sqrt(dt) N(0, 1)  (Uhlenbeck &
// Ornstein 1930; as in SB3). Each step draws the actions in order from one stream.
#pragma once

#include <cmath>

#include "config/schema.hpp"
#include "pendulum/model/model.hpp"
#include "pendulum/rng.hpp"

namespace trainer {

struct ActionNoise {
  bool ou;
  double sigma, theta, dt;
  double state[pendulum::Model::kMaxActionDim] = {};  // the OU processes, per action

  explicit ActionNoise(const AgentConfig& a)
      : ou(a.exploration == "ou"), sigma(a.exploration_sigma), theta(a.ou_theta), dt(a.ou_dt) {}

  // The noise of action j at this step.
  double sample(pendulum::Rng& rng, int j) {
    if (!ou) return sigma * rng.normal();
    double& x = state[j];
    x += theta * (-x) * dt + sigma * std::sqrt(dt) * rng.normal();
    return x;
  }
  void reset() {
    for (double& x : state) x = 0.0;
  }
};

}  // namespace trainer
