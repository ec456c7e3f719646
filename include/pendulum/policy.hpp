// Controllers: callables void(const double* obs, int step, double* action) that write
// Model::action_dim() actions (before clipping) from an observation.
#pragma once

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "pendulum/learning/mlp.hpp"
#include "pendulum/model/axis.hpp"
#include "pendulum/model/params.hpp"

namespace pendulum {

// The gains of the classical controller on one axis.
struct AxisGains {
  double kp = 0.0;  // N m/rad
  double kd = 0.0;  // N m s/rad
  double ki = 0.0;  // N m/(rad s)
};

// The classical controller of posture (Peterka 2002; Maurer & Peterka 2005; spec model.md,
// "The classical controller"), on the observation y the model gives (delayed, noisy):
//   tau_nc = -kp * y_theta - kd * y_omega - ki * I,   I = sum over steps so far of y_theta * dt
// saturated at tau_max by the model's action clip. Each axis runs this law with its own gains on
// its part of the observation, into its action. The integrals are this object's state: use a
// fresh one (or reset()) per run.
struct ClassicalController {
  // One axis's law: its gains, torque limit, where its observation starts, and its integral.
  struct Axis {
    AxisGains gains;
    double tau_max = 1.0;   // N m, converts torque to action
    int offset = 0;         // the axis's first observation entry
    double integral = 0.0;  // I, rad s
  };
  double dt;  // s, the integration step of I
  int axes = 1;
  Axis axis[kMaxAxes];

  // One axis: gains in N m/rad, N m s/rad, N m/(rad s); the torque limit, N m; the step, s.
  ClassicalController(double kp, double kd, double ki, double tau_max, double dt_) : dt(dt_) {
    axis[0] = {{kp, kd, ki}, tau_max, 0};
  }
  // Every axis of p, gains[a] for axis a (p.axes() of them), in SI units.
  ClassicalController(const Params& p, const AxisGains* gains) : dt(p.dt), axes(p.axes()) {
    for (int a = 0; a < axes; ++a) axis[a] = {gains[a], p.axis(a).tau_max, a * p.axis_observation_dim()};
  }

  void reset() {
    for (Axis& a : axis) a.integral = 0.0;
  }
  void operator()(const double* obs, int /*step*/, double* action) {
    for (int j = 0; j < axes; ++j) {
      Axis& a = axis[j];
      const double* y = obs + a.offset;
      if (a.gains.ki == 0.0) {
        action[j] = (-a.gains.kp * y[0] - a.gains.kd * y[1]) / a.tau_max;
        continue;
      }
      a.integral += y[0] * dt;
      action[j] = (-a.gains.kp * y[0] - a.gains.kd * y[1] - a.gains.ki * a.integral) / a.tau_max;
    }
  }
};

// A linear time-invariant controller of the observation y, with n_z states of its own:
//   a[k] = H z[k] + D y[k],   z[k+1] = F z[k] + E y[k],   z[0] = Z y[0]
// A static linear policy has none (a = D y). The LQG controller of the linearised model
// (pendulum_core.model.linear) is one: z is its Kalman filter's prediction of the state, and
// Z y[0] its estimate from the first observation and the reset's law. Shapes: F [n_z, n_z],
// E and Z [n_z, p], H [m, n_z], D [m, p] for m actions and p observations.
struct LinearController {
  Eigen::MatrixXd F, E, H, D, Z;
  Eigen::VectorXd z;       // [n_z], the controller's state
  Eigen::VectorXd z_next;  // [n_z], workspace
  bool started = false;    // z has been set from a first observation

  LinearController(Eigen::MatrixXd F_, Eigen::MatrixXd E_, Eigen::MatrixXd H_, Eigen::MatrixXd D_,
                   Eigen::MatrixXd Z_ = {})
      : F(std::move(F_)), E(std::move(E_)), H(std::move(H_)), D(std::move(D_)), Z(std::move(Z_)) {
    const auto n = F.rows();
    if (Z.size() == 0) Z = Eigen::MatrixXd::Zero(n, D.cols());
    const auto shape = [](const Eigen::MatrixXd& x) {
      return "[" + std::to_string(x.rows()) + ", " + std::to_string(x.cols()) + "]";
    };
    if (F.cols() != n || E.rows() != n || E.cols() != D.cols() || H.rows() != D.rows() || H.cols() != n ||
        Z.rows() != n || Z.cols() != D.cols()) {
      throw std::invalid_argument("linear controller: F " + shape(F) + ", E " + shape(E) + ", H " + shape(H) +
                                  ", D " + shape(D) + " and Z " + shape(Z) +
                                  " must be [n, n], [n, p], [m, n], [m, p] and [n, p]");
    }
    if (!F.allFinite() || !E.allFinite() || !H.allFinite() || !D.allFinite() || !Z.allFinite()) {
      throw std::invalid_argument("linear controller: its matrices must be finite");
    }
    z = Eigen::VectorXd::Zero(n);
    z_next.resize(n);
  }
  int observation_dim() const { return static_cast<int>(D.cols()); }
  int action_dim() const { return static_cast<int>(D.rows()); }

  void reset() {
    z.setZero();
    started = false;
  }
  void operator()(const double* obs, int /*step*/, double* action) {
    const Eigen::Map<const Eigen::VectorXd> y(obs, D.cols());
    Eigen::Map<Eigen::VectorXd> a(action, D.rows());
    a.noalias() = D * y;
    if (z.size() == 0) return;
    if (!started) {
      z.noalias() = Z * y;
      started = true;
    }
    a.noalias() += H * z;
    z_next.noalias() = F * z;
    z_next.noalias() += E * y;
    z.swap(z_next);
  }
};

// A fixed open-loop action sequence: actions[step * dim .. (step + 1) * dim).
struct ActionSequencePolicy {
  const double* actions;
  std::size_t steps;
  int dim = 1;

  void operator()(const double* /*obs*/, int step, double* action) const {
    if (static_cast<std::size_t>(step) >= steps) throw std::out_of_range("action sequence exhausted");
    for (int j = 0; j < dim; ++j) action[j] = actions[static_cast<std::size_t>(step) * dim + j];
  }
};

// A trained actor.
struct MlpPolicy {
  const Mlp* mlp;
  void operator()(const double* obs, int /*step*/, double* action) const { mlp->forward(obs, action); }
};

// A trained context policy (context.hpp) at fixed parameters: the actor sees the model's
// observation followed by `inputs`, the context's normalised values (Context::inputs).
struct ContextPolicy {
  const Mlp* mlp;
  std::vector<double> inputs;
  mutable std::vector<double> x;  // workspace: observation, then inputs

  ContextPolicy(const Mlp* mlp_, std::vector<double> inputs_) : mlp(mlp_), inputs(std::move(inputs_)) {
    if (static_cast<int>(inputs.size()) >= mlp->input_dim()) {
      throw std::invalid_argument("a context policy of " + std::to_string(mlp->input_dim()) + " inputs cannot take " +
                                  std::to_string(inputs.size()) + " context values and an observation");
    }
    x.resize(static_cast<std::size_t>(mlp->input_dim()));
    std::copy(inputs.begin(), inputs.end(), x.end() - static_cast<std::ptrdiff_t>(inputs.size()));
  }
  int observation_dim() const { return mlp->input_dim() - static_cast<int>(inputs.size()); }
  void operator()(const double* obs, int /*step*/, double* action) const {
    std::copy(obs, obs + observation_dim(), x.begin());
    mlp->forward(x.data(), action);
  }
};

}  // namespace pendulum
