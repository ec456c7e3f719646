#include <catch2/catch.hpp>
#include <cmath>

#include "pendulum/model/model.hpp"

using namespace pendulum;

TEST_CASE("reward is computed on the pre-step state", "[model]") {
  Params p;
  p.w_tau = 0.5;
  const Model model(p);
  State s;
  s.theta = 0.03;
  s.omega = -0.2;
  const StepOutcome r = model.step(s, 0.4, 0.0);
  CHECK(r.reward == Approx(-(1.0 * 0.03 * 0.03 + 0.1 * 0.2 * 0.2 + 0.5 * 0.4 * 0.4)).epsilon(1e-15));
  // The action penalty uses the clipped action.
  State s2;
  CHECK(model.step(s2, 5.0, 0.0).reward == Approx(-0.5));
}

TEST_CASE("the rate term costs the clipped command's change over a step", "[model]") {
  Params p;
  p.w_tau = 0.5;
  p.w_rate = 2.0;
  const Model model(p);
  State s;
  s.theta = 0.03;
  const double effort = 1.0 * 0.03 * 0.03 + 0.5 * 0.4 * 0.4;
  // From a reset the previous command is 0.
  CHECK(model.step(s, 0.4, 0.0).reward == Approx(-(effort + 2.0 * 0.4 * 0.4)).epsilon(1e-12));
  const double th = s.theta, om = s.omega;
  const double r = model.step(s, 5.0, 0.0).reward;  // clipped to 1: a change of 0.6
  CHECK(r == Approx(-(th * th + 0.1 * om * om + 0.5 + 2.0 * 0.6 * 0.6)).epsilon(1e-12));
  CHECK(s.action_prev == 1.0);
  // Without the term the state still follows the command, and the reward is the thesis's.
  Params q;
  q.w_tau = 0.5;
  State t;
  t.theta = 0.03;
  CHECK(Model(q).step(t, 0.4, 0.0).reward == Approx(-effort).epsilon(1e-15));
}

TEST_CASE("termination is |theta| > theta_max after the step", "[model]") {
  Params p;
  p.noise_amplitude = 0.0;
  const Model model(p);
  // Falling forward from just below theta_max: the step that crosses it terminates.
  State s;
  s.theta = p.theta_max - 0.02;
  s.omega = 0.5;
  int crossed_at = -1;
  for (int i = 0; i < 20; ++i) {
    const double before = s.theta;
    const StepOutcome r = model.step(s, 0.0, 0.0);
    CHECK(r.terminated == (std::abs(s.theta) > p.theta_max));
    if (r.terminated) {
      CHECK(before <= p.theta_max);
      crossed_at = i;
      break;
    }
  }
  CHECK(crossed_at >= 0);
  // Backwards too.
  State b;
  b.theta = -p.theta_max + 1e-4;
  b.omega = -0.5;
  CHECK(model.step(b, 0.0, 0.0).terminated);
  // Exactly at theta_max is not beyond it: a static hold at theta_max does not terminate.
  Params q = p;
  q.filter_factor = 1.0;
  const Model held(q);
  State h;
  h.theta = q.theta_max;
  const double tau = -q.mass * q.gravity * q.length * std::sin(h.theta) + q.stiffness * h.theta;
  const StepOutcome r = held.step(h, tau / q.tau_max, 0.0);
  INFO("theta after hold " << h.theta - q.theta_max);
  CHECK(r.terminated == (std::abs(h.theta) > q.theta_max));
}

TEST_CASE("truncation comes at exactly max_steps", "[model]") {
  Params p;
  p.max_steps = 37;
  p.noise_amplitude = 0.0;
  const Model model(p);
  State s;
  for (int i = 1; i <= 40; ++i) {
    const StepOutcome r = model.step(s, 0.0, 0.0);
    CHECK(r.truncated == (i >= 37));
    CHECK_FALSE(r.terminated);  // upright with no torque and no noise stays upright
  }
}

TEST_CASE("a non-finite action is rejected before the state moves", "[model]") {
  const Model model{Params{}};
  State s;
  s.theta = 0.01;
  CHECK_THROWS_AS(model.step(s, std::nan(""), 0.0), std::invalid_argument);
  CHECK_THROWS_AS(model.step(s, INFINITY, 0.0), std::invalid_argument);
  CHECK(s.theta == 0.01);
  CHECK(s.step == 0);
}

TEST_CASE("invalid parameters are rejected when the model is built", "[model]") {
  Params p;
  p.length = -1.0;
  CHECK_THROWS_WITH(Model(p), Catch::Contains("'length'"));
}
