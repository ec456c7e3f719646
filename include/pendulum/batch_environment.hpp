// N independent stance environments stepped by one call, structure-of-arrays outputs.
// Environment i after reset(seed) follows exactly Environment(params, seed + i).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "pendulum/model/model.hpp"

namespace pendulum {

// Caller-owned output arrays for BatchEnvironment::step. Shapes: [n * obs_dim] for the
// observations, [n] for the rest. Any pointer but observation may be null.
struct BatchStepOutput {
  double* observation = nullptr;        // after the step; after the automatic reset where one happened
  double* final_observation = nullptr;  // after the step, before any reset: the transition's next state
  double* reward = nullptr;
  std::uint8_t* terminated = nullptr;
  std::uint8_t* truncated = nullptr;
  std::array<double*, kSignalCount> signals{};  // [n] each, in for_each_signal's order, units as listed there
};

class BatchEnvironment {
 public:
  // autoreset: an environment that terminates or truncates is reset in the same call,
  // from its continuing stream (Gymnasium's "same-step" autoreset).
  BatchEnvironment(const Params& p, int n, std::uint64_t seed = 0, bool autoreset = true)
      : model_(p), autoreset_(autoreset), noise_(static_cast<std::size_t>(model_.noise_dim())) {
    if (n < 1) throw std::invalid_argument("number of environments must be >= 1, got " + std::to_string(n));
    states_.resize(n);
    rngs_.resize(n);
    reset(seed);
  }

  int size() const { return static_cast<int>(states_.size()); }
  int observation_dim() const { return model_.observation_dim(); }
  int action_dim() const { return model_.action_dim(); }
  const Model& model() const { return model_; }
  bool autoreset() const { return autoreset_; }
  const std::vector<State>& states() const { return states_; }
  std::vector<Rng>& rngs() { return rngs_; }

  // Reseed environment i with seed + i and draw its initial state.
  void reset(std::uint64_t seed) {
    for (int i = 0; i < size(); ++i) reset_one(i, seed + static_cast<std::uint64_t>(i));
  }
  // Draw every initial state from the continuing streams (no reseed).
  void reset() {
    for (int i = 0; i < size(); ++i) states_[i] = model_.initial_state(rngs_[i]);
  }
  void reset_one(int i, std::uint64_t seed) {
    rngs_.at(i).reseed(seed);
    states_[i] = model_.initial_state(rngs_[i]);
  }

  // Writes [n * obs_dim] observations.
  void observe(double* out) const {
    const int d = observation_dim();
    for (int i = 0; i < size(); ++i) model_.observe(states_[i], out + i * d);
  }

  // actions: [n * action_dim]. All actions are checked before any environment moves.
  void step(const double* actions, const BatchStepOutput& out) {
    const int n = size();
    const int d = observation_dim();
    const int m = action_dim();
    for (int i = 0; i < n * m; ++i) {
      if (!std::isfinite(actions[i])) {
        throw std::invalid_argument("action[" + std::to_string(i / m) + "] must be finite, got " +
                                    std::to_string(actions[i]));
      }
    }
    for (int i = 0; i < n; ++i) {
      State& s = states_[i];
      model_.draw_noise(rngs_[i], noise_.data());
      const StepOutcome r = model_.step(s, actions + i * m, noise_.data());
      if (out.final_observation) model_.observe(s, out.final_observation + i * d);
      if (autoreset_ && (r.terminated || r.truncated)) s = model_.initial_state(rngs_[i]);
      model_.observe(s, out.observation + i * d);
      if (out.reward) out.reward[i] = r.reward;
      if (out.terminated) out.terminated[i] = r.terminated;
      if (out.truncated) out.truncated[i] = r.truncated;
      int k = 0;
      for_each_signal([&](const char*, int, SignalValue value, const char*, const char*) {
        if (out.signals[k]) out.signals[k][i] = value(r);
        ++k;
      });
    }
  }

 private:
  Model model_;
  bool autoreset_;
  std::vector<double> noise_;
  std::vector<State> states_;
  std::vector<Rng> rngs_;
};

}  // namespace pendulum
