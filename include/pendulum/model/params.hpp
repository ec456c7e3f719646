// Model parameters: constant for the lifetime of an environment (the "model" half of
// the model/state split). Equations and defaults: shared/spec/model.md.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

namespace pendulum {

inline constexpr double kPi = 3.14159265358979323846;

struct Params {
  // Body and ankle, spec "Body and ankle".
  double mass = 65.0;        // body mass above the ankle, kg
  double length = 1.1;       // ankle to centre of mass, m
  double gravity = 9.8;      // gravitational acceleration, m/s^2
  double inertia = 0.0;      // moment of inertia about the ankle, kg m^2; 0 = point mass m*l^2
  double damping = 0.8;      // passive ankle damping b, N m s/rad
  double stiffness = 8.0;    // passive ankle stiffness k, N m/rad
  // Torque channel, spec "Controller torque, noise and filter".
  double tau_max = 300.0;                    // torque at action +-1, N m
  double noise_amplitude = 6.324555320336759;  // motor noise SD c, N m (sqrt(40))
  double filter_factor = 0.83;               // first-order filter lambda, dimensionless in (0, 1]
  // Integration and episode, spec "Integration" and "Observation, reward, episode".
  double dt = 0.01;                 // RK4 step, s
  double theta_max = kPi / 8.0;     // termination when |theta| exceeds this, rad
  int max_steps = 1000;             // truncation after this many steps, steps
  double w_theta = 1.0;             // reward weight on theta^2, 1/rad^2
  double w_omega = 0.1;             // reward weight on omega^2, s^2/rad^2
  double w_tau = 0.0;               // reward weight on (tau_nc/tau_max)^2, dimensionless
  double theta0_max = 5.0 * kPi / 180.0;  // reset draws theta_0 ~ U(-theta0_max, theta0_max), rad
  double omega0_max = 0.0625;       // reset draws omega_0 ~ U(-omega0_max, omega0_max), rad/s
  bool observe_torque = false;      // append the previous applied torque tau(t-1), N m, to the observation

  // Moment of inertia actually used, kg m^2.
  double effective_inertia() const { return inertia > 0.0 ? inertia : mass * length * length; }
  // Observation length: [theta, omega] or [theta, omega, tau(t-1)].
  int observation_dim() const { return observe_torque ? 3 : 2; }
};

// Calls f(name, member pointer, description) for every field, in declaration order. The
// one list of names that JSON configs, the Python bindings and Gymnasium keywords share.
template <class F>
void for_each_field(F&& f) {
  f("mass", &Params::mass, "body mass above the ankle, kg");
  f("length", &Params::length, "ankle to centre of mass, m");
  f("gravity", &Params::gravity, "gravitational acceleration, m/s^2");
  f("inertia", &Params::inertia, "moment of inertia about the ankle, kg m^2; 0 = point mass m*l^2");
  f("damping", &Params::damping, "passive ankle damping b, N m s/rad");
  f("stiffness", &Params::stiffness, "passive ankle stiffness k, N m/rad");
  f("tau_max", &Params::tau_max, "controller torque at action +-1, N m");
  f("noise_amplitude", &Params::noise_amplitude, "motor noise standard deviation c, N m");
  f("filter_factor", &Params::filter_factor, "first-order torque filter factor lambda, in (0, 1]");
  f("dt", &Params::dt, "RK4 integration step, s");
  f("theta_max", &Params::theta_max, "termination lean |theta|, rad");
  f("max_steps", &Params::max_steps, "truncation after this many steps");
  f("w_theta", &Params::w_theta, "reward weight on theta^2, 1/rad^2");
  f("w_omega", &Params::w_omega, "reward weight on omega^2, s^2/rad^2");
  f("w_tau", &Params::w_tau, "reward weight on (tau_nc/tau_max)^2");
  f("theta0_max", &Params::theta0_max, "reset draws theta_0 ~ U(-theta0_max, theta0_max), rad");
  f("omega0_max", &Params::omega0_max, "reset draws omega_0 ~ U(-omega0_max, omega0_max), rad/s");
  f("observe_torque", &Params::observe_torque, "append the previous applied torque tau(t-1), N m, to the observation");
}

namespace detail {
inline void require(bool ok, const char* field, double value, const char* rule) {
  if (!ok) {
    throw std::invalid_argument(std::string("invalid parameter '") + field + "' = " +
                                std::to_string(value) + ": must be " + rule);
  }
}
}  // namespace detail

// Throws std::invalid_argument naming the first offending field.
inline void validate(const Params& p) {
  using detail::require;
  auto finite = [](double x) { return std::isfinite(x); };
  require(finite(p.mass) && p.mass > 0, "mass", p.mass, "a finite number > 0 (kg)");
  require(finite(p.length) && p.length > 0, "length", p.length, "a finite number > 0 (m)");
  require(finite(p.gravity) && p.gravity > 0, "gravity", p.gravity, "a finite number > 0 (m/s^2)");
  require(finite(p.inertia) && p.inertia >= 0, "inertia", p.inertia,
          "a finite number >= 0 (kg m^2; 0 means m*l^2)");
  require(finite(p.damping) && p.damping >= 0, "damping", p.damping, "a finite number >= 0 (N m s/rad)");
  require(finite(p.stiffness) && p.stiffness >= 0, "stiffness", p.stiffness,
          "a finite number >= 0 (N m/rad)");
  require(finite(p.tau_max) && p.tau_max > 0, "tau_max", p.tau_max, "a finite number > 0 (N m)");
  require(finite(p.noise_amplitude) && p.noise_amplitude >= 0, "noise_amplitude", p.noise_amplitude,
          "a finite number >= 0 (N m)");
  require(finite(p.filter_factor) && p.filter_factor > 0 && p.filter_factor <= 1, "filter_factor",
          p.filter_factor, "in (0, 1]");
  require(finite(p.dt) && p.dt > 0, "dt", p.dt, "a finite number > 0 (s)");
  require(finite(p.theta_max) && p.theta_max > 0 && p.theta_max <= kPi / 2, "theta_max", p.theta_max,
          "in (0, pi/2] (rad)");
  require(p.max_steps >= 1, "max_steps", p.max_steps, ">= 1");
  require(finite(p.w_theta) && p.w_theta >= 0, "w_theta", p.w_theta, "a finite number >= 0");
  require(finite(p.w_omega) && p.w_omega >= 0, "w_omega", p.w_omega, "a finite number >= 0");
  require(finite(p.w_tau) && p.w_tau >= 0, "w_tau", p.w_tau, "a finite number >= 0");
  require(finite(p.theta0_max) && p.theta0_max >= 0 && p.theta0_max < p.theta_max, "theta0_max",
          p.theta0_max, ">= 0 and below theta_max (rad)");
  require(finite(p.omega0_max) && p.omega0_max >= 0, "omega0_max", p.omega0_max, "a finite number >= 0 (rad/s)");
}

}  // namespace pendulum
