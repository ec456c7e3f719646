#include <catch2/catch.hpp>
#include <vector>

#include "pendulum/learning/n_step.hpp"

using namespace pendulum;

namespace {
Transition step(int k, bool terminated = false, bool truncated = false) {
  Transition t;
  t.obs = {float(k)};
  t.action = {0.f};
  t.reward = float(k + 1);  // rewards 1, 2, 3, ...
  t.next_obs = {float(k + 1)};
  t.terminated = terminated;
  t.truncated = truncated;
  return t;
}
}  // namespace

TEST_CASE("n-step returns sum discounted rewards and bootstrap n steps ahead", "[n_step]") {
  const double g = 0.9;
  NStepAccumulator acc(3, g);
  std::vector<Transition> out;
  auto emit = [&](const Transition& t) { out.push_back(t); };
  acc.push(step(0), emit);
  acc.push(step(1), emit);
  CHECK(out.empty());
  acc.push(step(2), emit);
  REQUIRE(out.size() == 1);
  CHECK(out[0].obs[0] == 0.f);
  CHECK(out[0].reward == Approx(1 + g * 2 + g * g * 3));
  CHECK(out[0].next_obs[0] == 3.f);
  CHECK(out[0].discount == Approx(g * g * g));
  CHECK_FALSE(out[0].terminated);
  acc.push(step(3), emit);
  REQUIRE(out.size() == 2);
  CHECK(out[1].reward == Approx(2 + g * 3 + g * g * 4));
}

TEST_CASE("an episode's end flushes shorter returns with its flags", "[n_step]") {
  const double g = 0.5;
  NStepAccumulator acc(3, g);
  std::vector<Transition> out;
  auto emit = [&](const Transition& t) { out.push_back(t); };
  acc.push(step(0), emit);
  acc.push(step(1, /*terminated=*/true), emit);
  REQUIRE(out.size() == 2);
  CHECK(out[0].reward == Approx(1 + g * 2));
  CHECK(out[0].terminated);
  CHECK(out[0].next_obs[0] == 2.f);
  CHECK(out[1].reward == Approx(2));
  CHECK(out[1].discount == Approx(g));
  CHECK(acc.pending().empty());
  acc.push(step(5, false, /*truncated=*/true), emit);
  REQUIRE(out.size() == 3);
  CHECK(out[2].truncated);
  CHECK_FALSE(out[2].terminated);
}

TEST_CASE("one-step accumulation passes transitions through", "[n_step]") {
  NStepAccumulator acc(1, 0.99);
  std::vector<Transition> out;
  acc.push(step(4), [&](const Transition& t) { out.push_back(t); });
  REQUIRE(out.size() == 1);
  CHECK(out[0].reward == 5.f);
  CHECK(out[0].discount == Approx(0.99));
  CHECK_THROWS(NStepAccumulator(0, 0.99));
}
