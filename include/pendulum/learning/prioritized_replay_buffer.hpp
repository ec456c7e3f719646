// Proportional prioritized replay (Schaul et al. 2016; thesis section 3.3):
//   priority p_i = (|delta_i| + eps)^alpha,  P(i) = p_i / sum_k p_k,
//   weight   w_i = (N * P(i))^-beta / max_k w_k,
// with max_k w_k taken over the whole buffer, i.e. at the smallest priority, so that
// weights lie in (0, 1] independently of which batch was drawn. New transitions get the
// largest priority seen so far, so each is replayed at least once with high probability.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "pendulum/learning/replay_buffer.hpp"
#include "pendulum/learning/sum_tree.hpp"

namespace pendulum {

// Linear annealing of the importance exponent from beta0 to 1 over `steps` steps.
inline double annealed_beta(double beta0, std::int64_t step, std::int64_t steps) {
  if (steps <= 0) return 1.0;
  const double frac = std::min(1.0, static_cast<double>(step) / static_cast<double>(steps));
  return beta0 + (1.0 - beta0) * frac;
}

class PrioritizedReplayBuffer {
 public:
  PrioritizedReplayBuffer(std::size_t capacity, int obs_dim, int action_dim, double alpha = 0.6,
                          double eps = 1e-6)
      : storage_(capacity, obs_dim, action_dim), tree_(capacity), alpha_(alpha), eps_(eps) {
    if (!(alpha >= 0.0) || !std::isfinite(alpha)) throw std::invalid_argument("alpha must be finite and >= 0");
    if (!(eps > 0.0) || !std::isfinite(eps)) throw std::invalid_argument("eps must be finite and > 0");
  }

  TransitionStorage& storage() { return storage_; }
  const TransitionStorage& storage() const { return storage_; }
  const SumTree& tree() const { return tree_; }
  std::size_t size() const { return storage_.size(); }
  std::size_t capacity() const { return storage_.capacity(); }
  double alpha() const { return alpha_; }
  double eps() const { return eps_; }
  double max_priority() const { return max_priority_; }  // largest |delta| + eps seen, before alpha

  std::size_t add(const float* obs, const float* action, float reward, const float* next_obs, bool terminated,
                  bool truncated, float discount) {
    const std::size_t slot = storage_.add(obs, action, reward, next_obs, terminated, truncated, discount);
    tree_.set(slot, std::pow(max_priority_, alpha_));
    return slot;
  }

  // Stratified proportional sampling: one draw from each of batch_size equal slices of the
  // total priority mass.
  void sample(std::size_t batch_size, double beta, Rng& rng, TransitionBatch& batch) const {
    storage_.check_batch(batch_size);
    if (!(beta >= 0.0) || !std::isfinite(beta)) throw std::invalid_argument("beta must be finite and >= 0");
    batch.resize(batch_size, storage_.obs_dim(), storage_.action_dim());
    const double total = tree_.total();
    const double slice = total / static_cast<double>(batch_size);
    const double n = static_cast<double>(storage_.size());
    const double max_weight = std::pow(n * tree_.min() / total, -beta);
    for (std::size_t j = 0; j < batch_size; ++j) {
      const double mass = std::min((static_cast<double>(j) + rng.uniform()) * slice, std::nextafter(total, 0.0));
      const std::size_t i = std::min(tree_.find(mass), storage_.size() - 1);
      batch.index[j] = static_cast<std::int64_t>(i);
      batch.weight[j] = static_cast<float>(std::pow(n * tree_.get(i) / total, -beta) / max_weight);
    }
    storage_.gather(batch);
  }

  // After replay: new priorities from the TD errors of the transitions at `index`.
  void update_priorities(const std::int64_t* index, const double* td_error, std::size_t count) {
    for (std::size_t j = 0; j < count; ++j) {
      if (index[j] < 0 || static_cast<std::size_t>(index[j]) >= storage_.size()) {
        throw std::out_of_range("priority index " + std::to_string(index[j]) + " is not a stored transition");
      }
      if (!std::isfinite(td_error[j])) throw std::invalid_argument("TD error must be finite");
    }
    for (std::size_t j = 0; j < count; ++j) {
      const double p = std::abs(td_error[j]) + eps_;
      max_priority_ = std::max(max_priority_, p);
      tree_.set(static_cast<std::size_t>(index[j]), std::pow(p, alpha_));
    }
  }

  // For checkpoints: the raw priority of a slot is recovered from its tree leaf.
  void restore_priority(std::size_t slot, double leaf_value) { tree_.set(slot, leaf_value); }
  void set_max_priority(double p) { max_priority_ = p; }

 private:
  TransitionStorage storage_;
  SumTree tree_;
  double alpha_, eps_;
  double max_priority_ = 1.0;
};

}  // namespace pendulum
