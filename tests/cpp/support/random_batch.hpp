// A mini-batch of random transitions, for tests and benchmarks of the agent's update: observations
// N(0, 0.1^2), actions U(-1, 1) (one, or one per axis), rewards U(-1, 0), a fifth of them terminal, discounts
// U(0.9, 1) and importance weights U(0.5, 1.5), so that every term of the losses is exercised.
#pragma once

#include <cstddef>

#include "pendulum/learning/replay_buffer.hpp"
#include "pendulum/rng.hpp"

namespace pendulum_test {

inline pendulum::TransitionBatch random_batch(std::size_t n, int obs_dim, pendulum::Rng& rng, int action_dim = 1) {
  pendulum::TransitionBatch b;
  b.resize(n, obs_dim, action_dim);
  for (auto& x : b.obs) x = static_cast<float>(0.1 * rng.normal());
  for (auto& x : b.next_obs) x = static_cast<float>(0.1 * rng.normal());
  for (auto& x : b.action) x = static_cast<float>(2.0 * rng.uniform() - 1.0);
  for (auto& x : b.reward) x = static_cast<float>(-rng.uniform());
  for (auto& x : b.terminated) x = rng.uniform() < 0.2 ? 1.0f : 0.0f;
  for (auto& x : b.discount) x = static_cast<float>(0.9 + 0.1 * rng.uniform());
  for (auto& x : b.weight) x = static_cast<float>(0.5 + rng.uniform());
  return b;
}

}  // namespace pendulum_test
