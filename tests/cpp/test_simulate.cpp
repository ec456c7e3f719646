#include <catch2/catch.hpp>
#include <vector>

#include "pendulum/environment.hpp"
#include "pendulum/policy.hpp"
#include "pendulum/simulate.hpp"

using namespace pendulum;

TEST_CASE("simulate reproduces stepping an Environment", "[simulate]") {
  Params p;
  const double mgl = p.mass * p.gravity * p.length;
  const LinearFeedbackPolicy pd{1.3 * mgl, 0.3 * mgl, p.tau_max};
  const Model model(p);
  Rng rng(21);
  const State initial = model.initial_state(rng);
  const Trajectory tr = simulate(model, pd, 3000, initial, rng);
  REQUIRE(tr.size() == 3000);
  CHECK_FALSE(tr.terminated);
  Environment env(p, 21);  // same seed: same initial draw, then the same noise
  for (std::size_t k = 0; k < tr.size(); ++k) {
    const auto o = env.observation();
    REQUIRE(tr.theta[k] == o[0]);
    REQUIRE(tr.omega[k] == o[1]);
    const StepResult r = env.step(pd(o.data(), static_cast<int>(k)));
    REQUIRE(tr.tau[k] == r.outcome.tau);
    REQUIRE(tr.cop[k] == r.outcome.cop);
    REQUIRE(tr.com[k] == r.outcome.com);
    REQUIRE(tr.t[k] == Approx(k * p.dt));
  }
}

TEST_CASE("simulate with given noise, and stopping on a fall", "[simulate]") {
  Params p;
  const Model model(p);
  std::vector<double> xi(500, 0.0), actions(500, 0.0);
  Rng rng(0);
  State s;
  s.theta = 0.1;
  const Trajectory tr = simulate(model, ActionSequencePolicy{actions.data(), actions.size()}, 500, s, rng, xi.data());
  // No torque, no noise: it falls forward and stops at the first step past theta_max.
  CHECK(tr.terminated);
  CHECK(tr.size() < 500);
  CHECK(tr.final_state.theta > p.theta_max);
  CHECK(tr.theta.back() <= p.theta_max);
  for (double tau : tr.tau) CHECK(tau == 0.0);
  const Trajectory all = simulate(model, ActionSequencePolicy{actions.data(), actions.size()}, 500, s, rng,
                                  xi.data(), /*stop_on_fall=*/false);
  CHECK(all.size() == 500);
  CHECK(all.terminated);
}
