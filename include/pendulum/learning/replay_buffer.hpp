// Uniform experience replay (thesis section 3.2): a fixed-capacity ring of transitions
// whose sampled mini-batches are contiguous row-major float arrays, ready to wrap as tensors.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "pendulum/rng.hpp"

namespace pendulum {

// The per-transition columns, row-major: obs, next_obs [n, obs_dim]; action [n, action_dim];
// reward, terminated, truncated, discount [n]. for_each is the one list that sizes them, fills
// them, gathers them into a batch and names them in checkpoints.
struct TransitionColumns {
  std::vector<float> obs, action, reward, next_obs;
  std::vector<float> terminated;  // 1 where the episode ended by failure: no bootstrap
  std::vector<float> truncated;   // 1 where it ended by the time limit: still bootstrapped
  std::vector<float> discount;    // factor on the bootstrapped value, gamma^n for an n-step return

  // f(name, column of a, column of b, values per transition) for two sets of columns, in storage order.
  template <class A, class B, class F>
  static void zip(A& a, B& b, int obs_dim, int action_dim, F&& f) {
    f("obs", a.obs, b.obs, obs_dim);
    f("next_obs", a.next_obs, b.next_obs, obs_dim);
    f("action", a.action, b.action, action_dim);
    f("reward", a.reward, b.reward, 1);
    f("terminated", a.terminated, b.terminated, 1);
    f("truncated", a.truncated, b.truncated, 1);
    f("discount", a.discount, b.discount, 1);
  }
  // f(name, column, values per transition).
  template <class F>
  void for_each(int obs_dim, int action_dim, F&& f) {
    zip(*this, *this, obs_dim, action_dim, [&](const char* name, auto& c, auto&, int width) { f(name, c, width); });
  }
  void resize(std::size_t n, int obs_dim, int action_dim) {
    for_each(obs_dim, action_dim, [&](const char*, std::vector<float>& c, int width) { c.resize(n * width); });
  }
};

// A mini-batch: the columns of `size` transitions, with weight and index [size].
struct TransitionBatch : TransitionColumns {
  std::size_t size = 0;
  std::vector<float> weight;        // importance-sampling weight (1 for uniform replay)
  std::vector<std::int64_t> index;  // storage slots, to update priorities after replay

  void resize(std::size_t n, int obs_dim, int action_dim) {
    size = n;
    TransitionColumns::resize(n, obs_dim, action_dim);
    weight.resize(n);
    index.resize(n);
  }
};

// The ring storage shared by the uniform and the prioritized buffer.
class TransitionStorage {
 public:
  TransitionStorage(std::size_t capacity, int obs_dim, int action_dim)
      : capacity_(capacity), obs_dim_(obs_dim), action_dim_(action_dim) {
    if (capacity == 0) throw std::invalid_argument("replay capacity must be >= 1");
    if (obs_dim < 1 || action_dim < 1) throw std::invalid_argument("obs_dim and action_dim must be >= 1");
    columns_.resize(capacity, obs_dim, action_dim);
  }

  std::size_t capacity() const { return capacity_; }
  std::size_t size() const { return size_; }
  std::size_t position() const { return position_; }  // slot the next add writes
  int obs_dim() const { return obs_dim_; }
  int action_dim() const { return action_dim_; }

  // Stores one transition and returns its slot; overwrites the oldest when full.
  std::size_t add(const float* obs, const float* action, float reward, const float* next_obs, bool terminated,
                  bool truncated, float discount) {
    const std::size_t slot = position_;
    auto& c = columns_;
    std::copy_n(obs, obs_dim_, c.obs.begin() + slot * obs_dim_);
    std::copy_n(next_obs, obs_dim_, c.next_obs.begin() + slot * obs_dim_);
    std::copy_n(action, action_dim_, c.action.begin() + slot * action_dim_);
    c.reward[slot] = reward;
    c.terminated[slot] = terminated ? 1.0f : 0.0f;
    c.truncated[slot] = truncated ? 1.0f : 0.0f;
    c.discount[slot] = discount;
    position_ = (position_ + 1) % capacity_;
    size_ = std::min(size_ + 1, capacity_);
    return slot;
  }

  // Copies the transitions at batch.index[0..n) into the batch's arrays.
  void gather(TransitionBatch& batch) const {
    TransitionColumns::zip(columns_, batch, obs_dim_, action_dim_,
                           [&](const char*, const std::vector<float>& from, std::vector<float>& to, int width) {
                             for (std::size_t j = 0; j < batch.size; ++j) {
                               const auto i = static_cast<std::size_t>(batch.index[j]);
                               std::copy_n(from.begin() + i * width, width, to.begin() + j * width);
                             }
                           });
  }

  void check_batch(std::size_t batch_size) const {
    if (batch_size == 0) throw std::invalid_argument("batch size must be >= 1");
    if (batch_size > size_) {
      throw std::invalid_argument("batch size " + std::to_string(batch_size) + " exceeds the " +
                                  std::to_string(size_) + " transitions stored");
    }
  }

  // Raw columns (each of capacity() rows), for checkpoints. Restoring sets every column and the
  // two counters.
  TransitionColumns& columns() { return columns_; }
  const TransitionColumns& columns() const { return columns_; }
  template <class F>
  void for_each_column(F&& f) { columns_.for_each(obs_dim_, action_dim_, f); }
  void set_counters(std::size_t size, std::size_t position) {
    if (size > capacity_ || position >= capacity_) throw std::invalid_argument("replay counters out of range");
    size_ = size;
    position_ = position;
  }

 private:
  std::size_t capacity_;
  int obs_dim_, action_dim_;
  std::size_t size_ = 0, position_ = 0;
  TransitionColumns columns_;
};

// Uniform sampling with replacement.
class ReplayBuffer {
 public:
  ReplayBuffer(std::size_t capacity, int obs_dim, int action_dim) : storage_(capacity, obs_dim, action_dim) {}

  TransitionStorage& storage() { return storage_; }
  const TransitionStorage& storage() const { return storage_; }
  std::size_t size() const { return storage_.size(); }
  std::size_t capacity() const { return storage_.capacity(); }

  std::size_t add(const float* obs, const float* action, float reward, const float* next_obs, bool terminated,
                  bool truncated, float discount) {
    return storage_.add(obs, action, reward, next_obs, terminated, truncated, discount);
  }

  void sample(std::size_t batch_size, Rng& rng, TransitionBatch& batch) const {
    storage_.check_batch(batch_size);
    batch.resize(batch_size, storage_.obs_dim(), storage_.action_dim());
    for (std::size_t j = 0; j < batch_size; ++j) batch.index[j] = static_cast<std::int64_t>(rng.below(storage_.size()));
    std::fill(batch.weight.begin(), batch.weight.end(), 1.0f);
    storage_.gather(batch);
  }

 private:
  TransitionStorage storage_;
};

}  // namespace pendulum
