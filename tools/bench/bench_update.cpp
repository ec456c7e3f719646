// Microbenchmark of one agent update on a random mini-batch (default agent and plain DDPG):
// build/bench_update [updates]. Times the update and the matrix products of its shapes.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "agent/agent.hpp"
#include "agent/backprop.hpp"
#include "support/random_batch.hpp"

using namespace trainer;
using Clock = std::chrono::steady_clock;

namespace {

double seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

void bench_agent(const char* name, const Config& c, int updates) {
  torch::manual_seed(0);
  Agent agent(c, c.env.observation_dim());
  pendulum::Rng rng(1);
  std::vector<pendulum::TransitionBatch> batches;
  for (int i = 0; i < 8; ++i) batches.push_back(pendulum_test::random_batch(c.agent.batch_size, agent.replay_obs_dim(), rng, agent.action_dim()));
  for (int i = 0; i < 200; ++i) agent.update(batches[i % 8], rng, nullptr);
  // Each figure is the fastest of ten blocks: on a shared VM the slower blocks time the neighbours.
  auto fastest = [&](auto&& body) {
    const int per_block = std::max(1, updates / 10);
    double best = 1e300;
    for (int block = 0; block < 10; ++block) {
      const auto t0 = Clock::now();
      for (int i = 0; i < per_block; ++i) body(i);
      best = std::min(best, seconds(t0) / per_block);
    }
    return best;
  };
  const double upd = fastest([&](int i) { agent.update(batches[i % 8], rng, nullptr); });
  const double crit =
      fastest([&](int i) { agent.critic_gradients(batches[i % 8], rng, Backprop::hand_derived, nullptr); });
  const double act = fastest([&](int i) { agent.actor_gradients(batches[i % 8], rng, Backprop::hand_derived); });
  const double exp = fastest([&](int) { (void)agent.export_actor(); });
  std::printf("%-11s update %7.1f us (%6.0f /s)  critic grads %6.1f us  actor grads %6.1f us  export %5.1f us\n", name,
              1e6 * upd, 1.0 / upd, 1e6 * crit, 1e6 * act, 1e6 * exp);
}

void bench_mm(bool ta, bool tb, std::int64_t m, std::int64_t n, std::int64_t k, int reps) {
  std::vector<float> a(m * k + k * m, 0.01f), b(n * k, 0.02f), c(m * n);
  const std::int64_t lda = ta ? m : k, ldb = tb ? k : n;
  for (int i = 0; i < 50; ++i) backprop::matmul(ta, tb, m, n, k, a.data(), lda, b.data(), ldb, c.data(), n);
  auto t0 = Clock::now();
  for (int i = 0; i < reps; ++i) backprop::matmul(ta, tb, m, n, k, a.data(), lda, b.data(), ldb, c.data(), n);
  const double s = seconds(t0) / reps;
  std::printf("  matmul %c%c m %5lld n %3lld k %5lld: %7.2f us  %6.1f GFLOP/s\n", ta ? 'T' : 'N', tb ? 'T' : 'N',
              (long long)m, (long long)n, (long long)k, 1e6 * s, 2.0 * m * n * k / s / 1e9);
}

}  // namespace

int main(int argc, char** argv) {
  const int updates = argc > 1 ? std::atoi(argv[1]) : 2000;
  torch::set_num_threads(1);
  Config def;
  bench_agent("default", def, updates);
  Config plain;
  plain.agent.odd_actor = false;
  plain.agent.smooth_temporal = 0.0;
  plain.agent.smooth_spatial = 0.0;
  plain.agent.n_step = 1;
  bench_agent("plain", plain, updates);
  Config two_axes = def;  // the ML axis: two actions, the odd actor over four sign patterns
  two_axes.env.ml_axis = true;
  bench_agent("default 2-D", two_axes, updates);
  for (std::int64_t rows : {256, 512, 1536}) {
    bench_mm(false, true, rows, 64, 64, 2000);  // forward, hidden layer
    bench_mm(false, true, rows, 64, 2, 2000);   // forward, first layer
    bench_mm(false, true, rows, 1, 64, 2000);   // forward, last layer
    bench_mm(true, false, 64, 64, rows, 2000);  // dW, hidden
    bench_mm(false, false, rows, 64, 64, 2000); // dx, hidden
    bench_mm(false, false, rows, 64, 1, 2000);  // dx, last layer
    bench_mm(true, false, 1, 64, rows, 2000);   // dW, last layer
    bench_mm(true, false, 64, 2, rows, 2000);   // dW, first layer
  }
  for (std::int64_t rows : {1024, 3072}) {  // two axes: the odd actor's four sign patterns
    bench_mm(false, true, rows, 2, 64, 2000);   // forward, last layer of two actions
    bench_mm(true, false, 2, 64, rows, 2000);   // dW, last layer
    bench_mm(true, false, 64, 4, rows, 2000);   // dW, first layer
    bench_mm(false, false, rows, 64, 2, 2000);  // dx, last layer
  }
}
