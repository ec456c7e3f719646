#include <catch2/catch.hpp>
#include <cmath>

#include "pendulum/model/model.hpp"

using namespace pendulum;

TEST_CASE("COP equals COM in a static lean held by the gravity-balancing torque", "[signals]") {
  Params p;
  p.noise_amplitude = 0.0;
  p.filter_factor = 1.0;  // the applied torque is exactly the controller's
  const Model model(p);
  for (double theta : {-0.1, 0.01, 0.05}) {
    State s;
    s.theta = theta;
    // I th'' = 0  <=>  tau = -m g l sin(theta) + k theta
    const double tau = -p.mass * p.gravity * p.length * std::sin(theta) + p.stiffness * theta;
    for (int i = 0; i < 100; ++i) {
      const StepOutcome r = model.step(s, tau / p.tau_max, 0.0);
      REQUIRE(r.axis[0].tau == Approx(tau).epsilon(1e-14));
      CHECK(r.axis[0].cop == Approx(r.axis[0].com).epsilon(1e-12));
      CHECK(r.axis[0].com == Approx(p.length * std::sin(theta)).epsilon(1e-12));
    }
    CHECK(s.theta == Approx(theta).epsilon(1e-10));
    CHECK(std::abs(s.omega) < 1e-12);
  }
}

TEST_CASE("COP is the moment balance of the spec", "[signals]") {
  Params p;
  const SwaySignals sig(p);
  const double th = 0.02, om = 0.1, tau = -140.0;
  CHECK(sig.cop(th, om, tau) == Approx(-(tau - p.damping * om - p.stiffness * th) / (p.mass * p.gravity)));
  CHECK(sig.com(th) == Approx(p.length * std::sin(th)));
}
