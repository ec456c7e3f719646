// A single stance environment: a Model, its State and its own noise stream.
#pragma once

#include <array>
#include <cstdint>

#include "pendulum/model/model.hpp"

namespace pendulum {

// Observation storage; the first Model::observation_dim() entries are meaningful.
using Observation = std::array<double, 3>;

struct StepResult {
  Observation observation;  // after the step
  StepOutcome outcome;      // reward, torques, COP/COM, flags
};

class Environment {
 public:
  explicit Environment(const Params& p = {}, std::uint64_t seed = 0) : model_(p), rng_(seed) { reset(seed); }

  const Model& model() const { return model_; }
  const Params& params() const { return model_.params(); }
  const State& state() const { return state_; }
  void set_state(const State& s) { state_ = s; }
  Rng& rng() { return rng_; }

  // Reseed the stream, then draw the initial state from it.
  Observation reset(std::uint64_t seed) {
    rng_.reseed(seed);
    return reset();
  }
  // Draw the initial state from the continuing stream.
  Observation reset() {
    state_ = model_.initial_state(rng_);
    return observation();
  }

  Observation observation() const {
    Observation o{};
    model_.observe(state_, o.data());
    return o;
  }

  StepResult step(double action) {
    Model::check_action(action);  // before the draw, so a rejected action leaves the stream as it was
    return step(action, rng_.normal());
  }
  // Step with a given standard-normal draw in place of the stream's.
  StepResult step(double action, double xi) {
    StepResult r;
    r.outcome = model_.step(state_, action, xi);
    r.observation = observation();
    return r;
  }

 private:
  Model model_;
  State state_;
  Rng rng_;
};

}  // namespace pendulum
