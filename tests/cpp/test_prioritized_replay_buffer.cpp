#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "pendulum/learning/prioritized_replay_buffer.hpp"

using namespace pendulum;

namespace {
void fill(PrioritizedReplayBuffer& buf, int n) {
  for (int k = 0; k < n; ++k) {
    const float obs[2] = {float(k), 0.f}, act[1] = {0.f};
    buf.add(obs, act, float(k), obs, false, false, 0.99f);
  }
}
}  // namespace

TEST_CASE("new transitions get the largest priority seen", "[per]") {
  PrioritizedReplayBuffer buf(8, 2, 1, 0.6);
  fill(buf, 2);
  CHECK(buf.tree().get(0) == Approx(1.0));
  const std::int64_t idx[1] = {0};
  const double td[1] = {3.0};
  buf.update_priorities(idx, td, 1);
  CHECK(buf.max_priority() == Approx(3.0 + 1e-6));
  CHECK(buf.tree().get(0) == Approx(std::pow(3.0 + 1e-6, 0.6)));
  fill(buf, 1);
  CHECK(buf.tree().get(2) == Approx(std::pow(3.0 + 1e-6, 0.6)));
}

TEST_CASE("sampling frequencies match the priorities (chi-square)", "[per]") {
  const double alpha = 0.6;
  PrioritizedReplayBuffer buf(8, 2, 1, alpha);
  fill(buf, 8);
  std::vector<std::int64_t> idx{0, 1, 2, 3, 4, 5, 6, 7};
  std::vector<double> td{0.1, 0.5, 1.0, 2.0, 0.05, 4.0, 0.3, 1.5};
  buf.update_priorities(idx.data(), td.data(), 8);
  std::vector<double> p(8);
  double total = 0;
  for (int i = 0; i < 8; ++i) total += p[i] = std::pow(std::abs(td[i]) + 1e-6, alpha);
  Rng rng(99);
  TransitionBatch batch;
  std::vector<double> counts(8, 0);
  const int rounds = 16000, batch_size = 8;
  for (int r = 0; r < rounds; ++r) {
    buf.sample(batch_size, 0.4, rng, batch);
    for (auto i : batch.index) counts[i] += 1;
  }
  double chi2 = 0;
  const double draws = rounds * batch_size;
  for (int i = 0; i < 8; ++i) {
    const double expected = draws * p[i] / total;
    chi2 += (counts[i] - expected) * (counts[i] - expected) / expected;
  }
  // 7 degrees of freedom; 24.32 is the 0.999 quantile (significance 0.001). Stratified draws
  // have less variance than multinomial ones, so this bound is conservative.
  INFO("chi2 = " << chi2);
  CHECK(chi2 < 24.32);
}

TEST_CASE("importance weights are (N P(i))^-beta over their maximum", "[per]") {
  const double alpha = 0.7, beta = 0.5;
  PrioritizedReplayBuffer buf(16, 2, 1, alpha);
  fill(buf, 6);
  std::vector<std::int64_t> idx{0, 1, 2, 3, 4, 5};
  std::vector<double> td{0.2, 1.0, -3.0, 0.7, 0.01, 2.0};
  buf.update_priorities(idx.data(), td.data(), 6);
  std::vector<double> prio(6);
  double total = 0, pmin = 1e300;
  for (int i = 0; i < 6; ++i) {
    prio[i] = std::pow(std::abs(td[i]) + 1e-6, alpha);
    total += prio[i];
    pmin = std::min(pmin, prio[i]);
  }
  Rng rng(5);
  TransitionBatch batch;
  for (int round = 0; round < 20; ++round) {
    buf.sample(6, beta, rng, batch);
    for (std::size_t j = 0; j < batch.size; ++j) {
      const auto i = batch.index[j];
      const double w = std::pow(6 * prio[i] / total, -beta) / std::pow(6 * pmin / total, -beta);
      CHECK(batch.weight[j] == Approx(w).epsilon(1e-6));
      CHECK(batch.weight[j] <= 1.0f);
      CHECK(batch.reward[j] == float(i));  // the row really is transition i
    }
  }
}

TEST_CASE("beta anneals linearly to 1", "[per]") {
  CHECK(annealed_beta(0.4, 0, 100) == Approx(0.4));
  CHECK(annealed_beta(0.4, 50, 100) == Approx(0.7));
  CHECK(annealed_beta(0.4, 100, 100) == Approx(1.0));
  CHECK(annealed_beta(0.4, 500, 100) == Approx(1.0));
}

TEST_CASE("prioritized buffer rejects bad input", "[per]") {
  PrioritizedReplayBuffer buf(4, 2, 1);
  fill(buf, 2);
  Rng rng(0);
  TransitionBatch batch;
  CHECK_THROWS(buf.sample(3, 0.4, rng, batch));
  const std::int64_t bad_idx[1] = {3};
  const double td[1] = {1.0};
  CHECK_THROWS(buf.update_priorities(bad_idx, td, 1));
  const std::int64_t ok_idx[1] = {0};
  const double nan_td[1] = {std::nan("")};
  CHECK_THROWS(buf.update_priorities(ok_idx, nan_td, 1));
  CHECK_THROWS(PrioritizedReplayBuffer(4, 2, 1, -0.1));
}
