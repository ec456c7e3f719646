// Closed-loop simulation of a whole trajectory, for sway analysis. Row k of a Trajectory
// describes step k: the pre-step state at t = k*dt, the torques applied over the step and
// the COP/COM at its start (spec model.md, "Signals for sway analysis").
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "pendulum/model/model.hpp"

namespace pendulum {

struct Trajectory {
  std::vector<double> t;       // s, [n]
  std::vector<double> theta;   // rad, [n]
  std::vector<double> omega;   // rad/s, [n]
  std::vector<double> action;  // unclipped policy output, [n]
  std::vector<double> tau_nc;  // controller torque, N m, [n]
  std::vector<double> tau;     // applied torque, N m, [n]
  std::vector<double> cop;     // m, [n]
  std::vector<double> com;     // m, [n]
  std::vector<double> reward;  // [n]
  bool terminated = false;     // |theta| exceeded theta_max at some step (the last row, if stop_on_fall)
  State final_state;           // state after the last row

  std::size_t size() const { return t.size(); }
  void resize(std::size_t n) {
    for (auto* v : {&t, &theta, &omega, &action, &tau_nc, &tau, &cop, &com, &reward}) v->resize(n);
  }
};

// Runs n_steps from `initial` (ignoring max_steps), or until the body falls when
// stop_on_fall. xi: n_steps standard-normal draws to use in place of rng's, or null.
template <class Policy>
Trajectory simulate(const Model& model, Policy&& policy, int n_steps, State initial, Rng& rng,
                    const double* xi = nullptr, bool stop_on_fall = true) {
  if (n_steps < 0) throw std::invalid_argument("n_steps must be >= 0, got " + std::to_string(n_steps));
  Trajectory traj;
  traj.resize(static_cast<std::size_t>(n_steps));
  State s = initial;
  double obs[3];
  const double dt = model.params().dt;
  std::size_t rows = 0;
  for (int k = 0; k < n_steps; ++k) {
    model.observe(s, obs);
    const double a = policy(static_cast<const double*>(obs), k);
    traj.t[k] = k * dt;
    traj.theta[k] = s.theta;
    traj.omega[k] = s.omega;
    traj.action[k] = a;
    const StepOutcome r = model.step(s, a, xi ? xi[k] : rng.normal());
    traj.tau_nc[k] = r.tau_nc;
    traj.tau[k] = r.tau;
    traj.cop[k] = r.cop;
    traj.com[k] = r.com;
    traj.reward[k] = r.reward;
    rows = static_cast<std::size_t>(k) + 1;
    if (r.terminated) {
      traj.terminated = true;
      if (stop_on_fall) break;
    }
  }
  traj.resize(rows);
  traj.final_state = s;
  return traj;
}

}  // namespace pendulum
