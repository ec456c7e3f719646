#include <catch2/catch.hpp>
#include <vector>

#include "pendulum/batch_environment.hpp"
#include "pendulum/environment.hpp"

using namespace pendulum;

TEST_CASE("batched environment i follows Environment(seed + i) exactly", "[batch]") {
  Params p;
  const int n = 5;
  BatchEnvironment batch(p, n, 100, /*autoreset=*/false);
  std::vector<Environment> singles;
  for (int i = 0; i < n; ++i) singles.emplace_back(p, 100 + i);
  std::vector<double> actions(n), obs(n * 2), reward(n), cop(n);
  BatchStepOutput out;
  out.observation = obs.data();
  out.reward = reward.data();
  out.signals[signal_index("cop")] = cop.data();
  for (int t = 0; t < 500; ++t) {
    for (int i = 0; i < n; ++i) actions[i] = 0.1 * (i - 2) - 3.0 * singles[i].observation()[0];
    batch.step(actions.data(), out);
    for (int i = 0; i < n; ++i) {
      const StepResult r = singles[i].step(actions[i]);
      REQUIRE(obs[2 * i] == r.observation[0]);
      REQUIRE(obs[2 * i + 1] == r.observation[1]);
      REQUIRE(reward[i] == r.outcome.reward);
      REQUIRE(cop[i] == r.outcome.axis[0].cop);
    }
  }
}

TEST_CASE("autoreset returns the reset observation and keeps the final one", "[batch]") {
  Params p;
  p.max_steps = 10;
  BatchEnvironment batch(p, 3, 0, /*autoreset=*/true);
  std::vector<double> actions(3, 0.0), obs(6), final_obs(6);
  std::vector<std::uint8_t> trunc(3), term(3);
  BatchStepOutput out;
  out.observation = obs.data();
  out.final_observation = final_obs.data();
  out.truncated = trunc.data();
  out.terminated = term.data();
  for (int t = 1; t <= 10; ++t) {
    batch.step(actions.data(), out);
    for (int i = 0; i < 3; ++i) {
      CHECK(bool(trunc[i]) == (t == 10));
      if (t < 10) CHECK(obs[2 * i] == final_obs[2 * i]);
    }
  }
  for (int i = 0; i < 3; ++i) {
    CHECK(obs[2 * i] != final_obs[2 * i]);
    CHECK(std::abs(obs[2 * i]) <= p.theta0_max);
    CHECK(batch.states()[i].step == 0);
  }
}

TEST_CASE("one bad action rejects the whole call and moves nothing", "[batch]") {
  BatchEnvironment batch(Params{}, 3, 0);
  const auto before = batch.states();
  std::vector<double> actions{0.0, std::nan(""), 0.0}, obs(6);
  BatchStepOutput out;
  out.observation = obs.data();
  CHECK_THROWS_WITH(batch.step(actions.data(), out), Catch::Contains("action[1]"));
  for (int i = 0; i < 3; ++i) CHECK(batch.states()[i].theta == before[i].theta);
  CHECK_THROWS(BatchEnvironment(Params{}, 0, 0));
}
