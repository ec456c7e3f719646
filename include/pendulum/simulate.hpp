// Closed-loop simulation of a whole trajectory, for sway analysis. Row k of a Trajectory
// describes step k: the pre-step state at t = k*dt, the policy's action and what the step
// produced: torques, disturbance, and the COP/COM at its start (spec model.md, "Signals for
// sway analysis").
#pragma once

#include <array>
#include <cstdint>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "pendulum/model/model.hpp"

namespace pendulum {

// The pre-step state and the action of one axis.
struct AxisRow {
  double theta = 0.0;   // rad, before the step
  double omega = 0.0;   // rad/s, before the step
  double action = 0.0;  // policy output before clipping, dimensionless
};

struct TrajectoryRow {
  double t;                 // s
  AxisRow axis[kMaxAxes];   // per axis, AP first (0 on the axes the model lacks)
  StepOutcome outcome;
};

// The columns of one axis (each axis has all of them), spelled per axis as the signals are.
struct AxisColumn {
  const char* name;
  double AxisRow::*member;
  const char* unit;
  const char* doc;
};
inline constexpr AxisColumn kAxisColumns[] = {
    {"theta", &AxisRow::theta, "rad", "lean before the step"},
    {"omega", &AxisRow::omega, "rad/s", "angular velocity before the step"},
    {"action", &AxisRow::action, "1", "policy output before clipping"},
};
inline constexpr int kAxisColumnCount = static_cast<int>(std::size(kAxisColumns));

inline constexpr auto kColumnTexts = spell_per_axis(kAxisColumns, NameRule::suffix, DocRule::adjective);

// Calls f(name, axis, unit, description, value(const TrajectoryRow&)) for every column, in order:
// t, each axis's state and action (AP's, then ML's), the signals (for_each_signal), the reward.
// axis is the axis a column belongs to, -1 for those of the whole model (t, reward): the one list
// the bindings' dict and Python's Trajectory are built from, which leave out the columns of the
// axes a model lacks.
template <class F>
void for_each_column(F&& f) {
  f("t", -1, "s", "time at the step's start", [](const TrajectoryRow& r) { return r.t; });
  for (int axis = 0; axis < kMaxAxes; ++axis) {
    for (int i = 0; i < kAxisColumnCount; ++i) {
      const auto member = kAxisColumns[i].member;
      const SpelledText& text = kColumnTexts[i][axis];
      f(text.name.c_str(), axis, kAxisColumns[i].unit, text.doc.c_str(),
        [axis, member](const TrajectoryRow& r) { return r.axis[axis].*member; });
    }
  }
  for_each_signal([&](const char* name, int axis, SignalValue value, const char* unit, const char* doc) {
    f(name, axis, unit, doc, [value](const TrajectoryRow& r) { return value(r.outcome); });
  });
  f("reward", -1, "1", "reward of the step", [](const TrajectoryRow& r) { return r.outcome.reward; });
}

struct Trajectory {
  std::vector<TrajectoryRow> rows;
  bool terminated = false;  // |theta| on some axis exceeded its limit at some step (the last row, if stop_on_fall)
  State final_state;        // state after the last row

  std::size_t size() const { return rows.size(); }
};

// Runs n_steps from `initial` (ignoring max_steps), or until the body falls when
// stop_on_fall, into traj (its rows' storage is reused: a caller that simulates again and
// again allocates once). noise: [n_steps * model.noise_dim()] standard-normal draws to use in
// place of rng's, or null.
template <class Policy>
void simulate_into(Trajectory& traj, const Model& model, Policy&& policy, int n_steps, State initial, Rng& rng,
                   const double* noise = nullptr, bool stop_on_fall = true) {
  if (n_steps < 0) throw std::invalid_argument("n_steps must be >= 0, got " + std::to_string(n_steps));
  model.check_state(initial);
  traj.rows.clear();
  traj.rows.reserve(static_cast<std::size_t>(n_steps));
  traj.terminated = false;
  State s = std::move(initial);
  std::vector<double> obs(static_cast<std::size_t>(model.observation_dim()));
  std::vector<double> draws(static_cast<std::size_t>(model.noise_dim()));
  const int noise_dim = model.noise_dim();
  const double dt = model.params().dt;
  for (int k = 0; k < n_steps; ++k) {
    model.observe(s, obs.data());
    double action[Model::kMaxActionDim] = {0.0, 0.0};
    policy(static_cast<const double*>(obs.data()), k, action);
    TrajectoryRow row{k * dt, {{s.theta, s.omega, action[0]}}, {}};
    if (!s.ml.empty()) row.axis[1] = {s.ml[0].theta, s.ml[0].omega, action[1]};
    const double* xi = noise ? noise + static_cast<std::size_t>(k) * noise_dim : draws.data();
    if (!noise) model.draw_noise(rng, draws.data());
    row.outcome = model.step(s, action, xi);
    traj.rows.push_back(row);
    if (row.outcome.terminated) {
      traj.terminated = true;
      if (stop_on_fall) break;
    }
  }
  traj.final_state = std::move(s);
}

template <class Policy>
Trajectory simulate(const Model& model, Policy&& policy, int n_steps, State initial, Rng& rng,
                    const double* noise = nullptr, bool stop_on_fall = true) {
  Trajectory traj;
  simulate_into(traj, model, std::forward<Policy>(policy), n_steps, std::move(initial), rng, noise, stop_on_fall);
  return traj;
}

}  // namespace pendulum
