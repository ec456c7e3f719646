// The trainer's replay memory: a uniform buffer, or a proportional prioritized one
// (agent.prioritized), behind one interface, so that the loop has no branch on the kind.
// Only the chosen buffer is built.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "config/schema.hpp"
#include "pendulum/learning/n_step.hpp"
#include "pendulum/learning/prioritized_replay_buffer.hpp"
#include "pendulum/learning/replay_buffer.hpp"
#include "pendulum/rng.hpp"
#include "run/checkpoint.hpp"

namespace trainer {

class Replay {
 public:
  // Rows of obs_dim observation values and action_dim actions, agent.buffer_size of them.
  Replay(const AgentConfig& a, int obs_dim, int action_dim) : beta0_(a.per_beta0) {
    const auto capacity = static_cast<std::size_t>(a.buffer_size);
    if (a.prioritized) {
      per_.emplace(capacity, obs_dim, action_dim, a.per_alpha, a.per_eps);
    } else {
      uniform_.emplace(capacity, obs_dim, action_dim);
    }
  }

  std::size_t size() const { return per_ ? per_->size() : uniform_->size(); }

  void add(const pendulum::Transition& x) {
    if (per_) {
      per_->add(x.obs.data(), x.action.data(), x.reward, x.next_obs.data(), x.terminated, x.truncated, x.discount);
    } else {
      uniform_->add(x.obs.data(), x.action.data(), x.reward, x.next_obs.data(), x.terminated, x.truncated, x.discount);
    }
  }

  // A mini-batch of n: uniform draws, or stratified by priority with the importance exponent
  // annealed from agent.per_beta0 to 1 over total_steps (pendulum::annealed_beta).
  void sample(std::size_t n, std::int64_t step, std::int64_t total_steps, pendulum::Rng& rng,
              pendulum::TransitionBatch& batch) const {
    if (per_) {
      per_->sample(n, pendulum::annealed_beta(beta0_, step, total_steps), rng, batch);
    } else {
      uniform_->sample(n, rng, batch);
    }
  }

  // Where an update writes the batch's |TD errors|: a prioritized buffer's new priorities
  // (reprioritize), nowhere for a uniform one.
  std::vector<double>* td_errors() { return per_ ? &td_abs_ : nullptr; }
  void reprioritize(const pendulum::TransitionBatch& batch) {
    if (per_) per_->update_priorities(batch.index.data(), td_abs_.data(), batch.size);
  }

  // The stored transitions [and priorities], for checkpoints (checkpoint.hpp).
  template <class V>
  void visit(V& v) {
    checkpoint::visit_storage(v, "replay", per_ ? per_->storage() : uniform_->storage());
    if (per_) checkpoint::visit_priorities(v, "per", *per_);
  }

 private:
  std::optional<pendulum::ReplayBuffer> uniform_;
  std::optional<pendulum::PrioritizedReplayBuffer> per_;
  double beta0_;
  std::vector<double> td_abs_;  // the last update's |TD errors|, one per batch row
};

}  // namespace trainer
