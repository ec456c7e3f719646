#include <catch2/catch.hpp>
#include <vector>

#include "pendulum/learning/replay_buffer.hpp"

using namespace pendulum;

namespace {
// Transition number k: obs = (k, -k), action = k/10, reward = 100k, next_obs = (k+1, -k-1).
void add_numbered(ReplayBuffer& buf, int k, bool terminated = false, bool truncated = false) {
  const float obs[2] = {float(k), float(-k)}, next[2] = {float(k + 1), float(-k - 1)}, act[1] = {k / 10.0f};
  buf.add(obs, act, 100.0f * k, next, terminated, truncated, 0.99f);
}
}  // namespace

TEST_CASE("ring buffer wraps around and overwrites the oldest", "[replay]") {
  ReplayBuffer buf(4, 2, 1);
  for (int k = 0; k < 6; ++k) add_numbered(buf, k, k == 5, k == 4);
  CHECK(buf.size() == 4);
  CHECK(buf.storage().position() == 2);
  // Slots now hold transitions 4, 5, 2, 3.
  const std::vector<float> expected_reward{400, 500, 200, 300};
  CHECK(buf.storage().columns().reward == expected_reward);
  CHECK(buf.storage().columns().obs[0] == 4.0f);
  CHECK(buf.storage().columns().obs[1] == -4.0f);
  CHECK(buf.storage().columns().next_obs[2] == 6.0f);
  CHECK(buf.storage().columns().terminated == std::vector<float>{0, 1, 0, 0});
  CHECK(buf.storage().columns().truncated == std::vector<float>{1, 0, 0, 0});
}

TEST_CASE("sampled batches are contiguous rows of whole transitions", "[replay]") {
  ReplayBuffer buf(100, 2, 1);
  for (int k = 0; k < 150; ++k) add_numbered(buf, k, k % 7 == 0);
  Rng rng(1);
  TransitionBatch batch;
  buf.sample(64, rng, batch);
  REQUIRE(batch.size == 64);
  REQUIRE(batch.obs.size() == 128);
  for (std::size_t j = 0; j < 64; ++j) {
    const float k = batch.obs[2 * j];
    CHECK(k >= 50.0f);  // 0..49 were overwritten
    CHECK(batch.obs[2 * j + 1] == -k);
    CHECK(batch.next_obs[2 * j] == k + 1);
    CHECK(batch.action[j] == Approx(k / 10.0f));
    CHECK(batch.reward[j] == 100.0f * k);
    CHECK(batch.terminated[j] == (int(k) % 7 == 0 ? 1.0f : 0.0f));
    CHECK(batch.discount[j] == 0.99f);
    CHECK(batch.weight[j] == 1.0f);
  }
}

TEST_CASE("uniform sampling covers the stored slots evenly", "[replay]") {
  ReplayBuffer buf(10, 2, 1);
  for (int k = 0; k < 10; ++k) add_numbered(buf, k);
  Rng rng(2);
  TransitionBatch batch;
  std::vector<int> counts(10, 0);
  for (int i = 0; i < 10000; ++i) {
    buf.sample(10, rng, batch);
    for (auto idx : batch.index) ++counts[idx];
  }
  // Chi-square, 9 degrees of freedom; 27.88 is its 0.999 quantile.
  double chi2 = 0;
  for (int c : counts) chi2 += (c - 10000.0) * (c - 10000.0) / 10000.0;
  CHECK(chi2 < 27.88);
}

TEST_CASE("a batch larger than the buffer is rejected", "[replay]") {
  ReplayBuffer buf(10, 2, 1);
  for (int k = 0; k < 3; ++k) add_numbered(buf, k);
  Rng rng(0);
  TransitionBatch batch;
  CHECK_THROWS_WITH(buf.sample(4, rng, batch), Catch::Contains("exceeds"));
  CHECK_THROWS(buf.sample(0, rng, batch));
  CHECK_THROWS(ReplayBuffer(0, 2, 1));
}
