// Ankle dynamics I*theta_ddot = tau + m*g*l*sin(theta) - b*omega - k*theta (spec model.md,
// "Body and ankle"), advanced by one classic RK4 step with tau held over the step
// (spec "Integration").
#pragma once

#include <cmath>

#include "pendulum/model/params.hpp"

namespace pendulum {

// Constants of the equation of motion, derived once from Params.
struct Dynamics {
  double gravity_torque;  // m*g*l, N m/rad
  double inv_inertia;     // 1/I, 1/(kg m^2)
  double damping;         // b, N m s/rad
  double stiffness;       // k, N m/rad

  explicit Dynamics(const Params& p)
      : gravity_torque(p.mass * p.gravity * p.length),
        inv_inertia(1.0 / p.effective_inertia()),
        damping(p.damping),
        stiffness(p.stiffness) {}

  // theta_ddot, rad/s^2, for lean theta (rad), velocity omega (rad/s) and ankle torque tau (N m).
  double acceleration(double theta, double omega, double tau) const {
    return (tau + gravity_torque * std::sin(theta) - damping * omega - stiffness * theta) * inv_inertia;
  }

  // One RK4 step of length dt (s) from (theta, omega), torque tau held constant.
  void rk4_step(double& theta, double& omega, double tau, double dt) const {
    const double h2 = 0.5 * dt;
    const double k1t = omega;
    const double k1w = acceleration(theta, omega, tau);
    const double k2t = omega + h2 * k1w;
    const double k2w = acceleration(theta + h2 * k1t, k2t, tau);
    const double k3t = omega + h2 * k2w;
    const double k3w = acceleration(theta + h2 * k2t, k3t, tau);
    const double k4t = omega + dt * k3w;
    const double k4w = acceleration(theta + dt * k3t, k4t, tau);
    theta += dt / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
    omega += dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
  }
};

}  // namespace pendulum
