// Environment throughput on one core: single Environment::step, BatchEnvironment::step and
// simulate(), each driven by the PD reference controller, and simulate() of the classical
// controller (PD + integral) on the delayed model (150 ms delay, sensory noise, slow
// disturbance), what a fit calls again and again. Prints one line per case and a JSON
// summary. Usage: bench_env [steps=20000000]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "pendulum/pendulum.hpp"

using namespace pendulum;
using Clock = std::chrono::steady_clock;

namespace {
volatile double sink;

template <class F>
double best_rate(long steps, F&& run, int repeats = 3) {
  double best = 0.0;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = Clock::now();
    run();
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    best = std::max(best, steps / s);
  }
  return best;
}
}  // namespace

int main(int argc, char** argv) {
  const long steps = argc > 1 ? std::atol(argv[1]) : 20000000L;
  Params p;
  p.max_steps = 1 << 30;  // measure stepping, not resets
  const double mgl = p.mass * p.gravity * p.length;
  const ClassicalController pd_gains(1.3 * mgl, 0.3 * mgl, 0.0, p.tau_max, p.dt);
  auto pd = [&](const double* obs, int k) {
    ClassicalController c = pd_gains;
    double a;
    c(obs, k, &a);
    return a;
  };

  const double single = best_rate(steps, [&] {
    Environment env(p, 1);
    double acc = 0;
    for (long i = 0; i < steps; ++i) {
      acc += env.step(pd(env.observation().data(), 0)).outcome.axis[0].cop;
    }
    sink = acc;
  });

  const int n = 1024;
  const double batched = best_rate(steps, [&] {
    BatchEnvironment batch(p, n, 1);
    std::vector<double> obs(n * 2), actions(n), reward(n), cop(n);
    batch.observe(obs.data());
    BatchStepOutput out;
    out.observation = obs.data();
    out.reward = reward.data();
    out.signals[signal_index("cop")] = cop.data();
    for (long t = 0; t < steps / n; ++t) {
      for (int i = 0; i < n; ++i) actions[i] = pd(&obs[2 * i], 0);
      batch.step(actions.data(), out);
    }
    sink = cop[0];
  });

  const double sim = best_rate(steps, [&] {
    const Model model(p);
    Rng rng(1);
    const long chunk = 6000;  // one 60 s run, the length the analysis uses
    for (long done = 0; done < steps; done += chunk) {
      ClassicalController c = pd_gains;
      const Trajectory tr = simulate(model, c, static_cast<int>(chunk), model.state_at(0.01, 0.0), rng, nullptr, false);
      sink = tr.rows.back().outcome.axis[0].cop;
    }
  });

  Params q = p;  // the delayed model of configs/presets/delayed.json, with sensory noise
  q.noise_amplitude = 2.0;
  q.muscle_time_constant = 0.1;
  q.slow_disturbance = 0.3;
  q.sensory_delay = 0.15;
  q.sensory_noise_theta = 2e-4;
  q.sensory_noise_omega = 1e-3;
  const double delayed = best_rate(steps, [&] {
    const Model model(q);
    Rng rng(1);
    const long chunk = 6000;
    for (long done = 0; done < steps; done += chunk) {
      ClassicalController c(1.2 * mgl, 0.35 * mgl, 0.05 * mgl, q.tau_max, q.dt);
      const Trajectory tr = simulate(model, c, static_cast<int>(chunk), model.initial_state(rng), rng, nullptr, false);
      sink = tr.rows.back().outcome.axis[0].cop;
    }
  });

  std::printf("single  Environment::step        %8.2f M steps/s  (%5.1f ns/step)\n", single / 1e6, 1e9 / single);
  std::printf("batched BatchEnvironment (n=%d) %8.2f M steps/s  (%5.1f ns/step)\n", n, batched / 1e6, 1e9 / batched);
  std::printf("simulate() 60 s runs, PD policy  %8.2f M steps/s  (%5.1f ns/step)\n", sim / 1e6, 1e9 / sim);
  std::printf("simulate() 60 s runs, PID, 150 ms delay, sensory noise, slow disturbance %8.2f M steps/s  (%5.1f ns/step)\n",
              delayed / 1e6, 1e9 / delayed);
  std::printf("{\"single\": %.0f, \"batched\": %.0f, \"simulate\": %.0f, \"simulate_delayed_pid\": %.0f}\n", single,
              batched, sim, delayed);
  return 0;
}
