#include <catch2/catch.hpp>
#include <cmath>

#include "pendulum/model/dynamics.hpp"

using namespace pendulum;

namespace {
struct Lean {
  double theta, omega;
};

Lean integrate(const Dynamics& d, Lean s, double tau, double dt, double t_end) {
  const int n = static_cast<int>(std::lround(t_end / dt));
  for (int i = 0; i < n; ++i) d.rk4_step(s.theta, s.omega, tau, dt);
  return s;
}
}  // namespace

TEST_CASE("RK4 is fourth order: halving dt cuts the error by about 16", "[dynamics]") {
  Params p;
  const Dynamics d(p);
  const Lean start{0.05, 0.0};
  const double tau = 10.0;  // N m, held
  const Lean ref = integrate(d, start, tau, 0.01 / 256, 1.0);
  const Lean coarse = integrate(d, start, tau, 0.02, 1.0);
  const Lean fine = integrate(d, start, tau, 0.01, 1.0);
  const double e_coarse = std::abs(coarse.theta - ref.theta);
  const double e_fine = std::abs(fine.theta - ref.theta);
  INFO("errors " << e_coarse << " " << e_fine);
  CHECK(e_coarse / e_fine == Approx(16.0).epsilon(0.1));
}

TEST_CASE("with b = k = 0 and no torque the energy is conserved", "[dynamics]") {
  Params p;
  p.damping = 0.0;
  p.stiffness = 0.0;
  const Dynamics d(p);
  const double I = p.effective_inertia(), mgl = p.mass * p.gravity * p.length;
  auto energy = [&](const Lean& s) { return 0.5 * I * s.omega * s.omega + mgl * std::cos(s.theta); };
  // The inverted pendulum falls through the bottom and swings: a hard 10 s test.
  Lean s{0.1, 0.0};
  const double e0 = energy(s);
  double worst = 0.0;
  for (int i = 0; i < 1000; ++i) {
    d.rk4_step(s.theta, s.omega, 0.0, p.dt);
    worst = std::max(worst, std::abs(energy(s) - e0));
  }
  INFO("worst |dE| = " << worst << " J against m*g*l = " << mgl);
  CHECK(std::abs(s.theta) > 1.0);  // it really swung
  CHECK(worst / mgl < 1e-5);
}

TEST_CASE("small leans follow the linearised solution", "[dynamics]") {
  // I th'' = (mgl - k) th - b th' + tau: th(t) = tau_eq + A e^{r1 t} + B e^{r2 t}
  Params p;
  const Dynamics d(p);
  const double I = p.effective_inertia(), mgl = p.mass * p.gravity * p.length, b = p.damping, k = p.stiffness;
  const double th0 = 1e-6, om0 = -2e-6, tau = 1e-4;
  const double disc = std::sqrt(b * b + 4.0 * I * (mgl - k));
  const double r1 = (-b + disc) / (2 * I), r2 = (-b - disc) / (2 * I);
  const double eq = -tau / (mgl - k);  // equilibrium of the linear system
  const double A = (om0 - r2 * (th0 - eq)) / (r1 - r2), B = (th0 - eq) - A;
  Lean s{th0, om0};
  double worst = 0.0;
  for (int i = 1; i <= 200; ++i) {  // 2 s: growth e^{3 t} keeps theta ~ 1e-3, sin(theta) ~ theta
    d.rk4_step(s.theta, s.omega, tau, p.dt);
    const double t = i * p.dt;
    const double lin = eq + A * std::exp(r1 * t) + B * std::exp(r2 * t);
    worst = std::max(worst, std::abs(s.theta - lin) / std::abs(lin));
  }
  INFO("worst relative deviation " << worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("acceleration is the spec's equation", "[dynamics]") {
  Params p;
  p.inertia = 80.0;
  const Dynamics d(p);
  const double th = 0.02, om = -0.1, tau = -12.0;
  const double expected = (tau + p.mass * p.gravity * p.length * std::sin(th) - p.damping * om - p.stiffness * th) / 80.0;
  CHECK(d.acceleration(th, om, tau) == Approx(expected).epsilon(1e-14));
}
