// n-step returns (thesis section 2.6.2; Sutton & Barto 2018, section 7.1):
//   R_t = sum_{i<m} gamma^i r_{t+i},  bootstrapped with gamma^m Q(s_{t+m}),  m = min(n, steps left).
// Transitions go in one step at a time; whole n-step transitions come out, the last ones
// of an episode with shorter horizons when it terminates or is truncated.
#pragma once

#include <cmath>
#include <deque>
#include <stdexcept>
#include <vector>

namespace pendulum {

struct Transition {
  std::vector<float> obs;       // [obs_dim]
  std::vector<float> action;    // [action_dim]
  float reward = 0.0f;
  std::vector<float> next_obs;  // [obs_dim]
  bool terminated = false;
  bool truncated = false;
  float discount = 1.0f;  // factor on the bootstrapped value: gamma^m
};

class NStepAccumulator {
 public:
  NStepAccumulator(int n, double gamma) : n_(n), gamma_(gamma) {
    if (n < 1) throw std::invalid_argument("n_step must be >= 1");
    if (!(gamma >= 0.0 && gamma <= 1.0)) throw std::invalid_argument("gamma must lie in [0, 1]");
  }

  int n() const { return n_; }
  const std::deque<Transition>& pending() const { return pending_; }
  void clear() { pending_.clear(); }
  void restore(std::deque<Transition> pending) { pending_ = std::move(pending); }

  // Adds one-step transition `t` and calls emit(const Transition&) for each finished n-step one.
  template <class Emit>
  void push(Transition t, Emit&& emit) {
    const bool done = t.terminated || t.truncated;
    pending_.push_back(std::move(t));
    if (done) {
      while (!pending_.empty()) emit_front(emit);
    } else if (static_cast<int>(pending_.size()) == n_) {
      emit_front(emit);
    }
  }

 private:
  template <class Emit>
  void emit_front(Emit&& emit) {
    Transition out = pending_.front();
    double ret = 0.0, discount = 1.0;
    for (const Transition& step : pending_) {
      ret += discount * step.reward;
      discount *= gamma_;
    }
    const Transition& last = pending_.back();
    out.reward = static_cast<float>(ret);
    out.next_obs = last.next_obs;
    out.terminated = last.terminated;
    out.truncated = last.truncated;
    out.discount = static_cast<float>(discount);
    pending_.pop_front();
    emit(static_cast<const Transition&>(out));
  }

  int n_;
  double gamma_;
  std::deque<Transition> pending_;
};

}  // namespace pendulum
