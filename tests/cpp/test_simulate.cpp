#include <catch2/catch.hpp>
#include <vector>

#include "pendulum/environment.hpp"
#include "pendulum/policy.hpp"
#include "pendulum/simulate.hpp"

using namespace pendulum;

namespace {
Params delayed_model() {
  Params p;
  p.sensory_delay = 0.15;
  p.sensory_noise_theta = 2e-4;
  p.sensory_noise_omega = 1e-3;
  p.slow_disturbance = 0.3;
  p.muscle_time_constant = 0.1;
  p.noise_amplitude = 2.0;
  p.observe_efference = true;
  return p;
}
}  // namespace

TEST_CASE("simulate reproduces stepping an Environment", "[simulate]") {
  const Params p = GENERATE(Params{}, delayed_model());
  const double mgl = p.mass * p.gravity * p.length;
  const double ki = p.sensory_delay > 0 ? 0.05 * mgl : 0.0;
  const Model model(p);
  Rng rng(21);
  const State initial = model.initial_state(rng);
  ClassicalController pd(1.3 * mgl, 0.4 * mgl, ki, p.tau_max, p.dt);
  const Trajectory tr = simulate(model, pd, 3000, initial, rng);
  REQUIRE(tr.size() == 3000);
  CHECK_FALSE(tr.terminated);
  Environment env(p, 21);  // same seed: same initial draw, then the same noise
  ClassicalController again(1.3 * mgl, 0.4 * mgl, ki, p.tau_max, p.dt);
  for (std::size_t k = 0; k < tr.size(); ++k) {
    const TrajectoryRow& row = tr.rows[k];
    REQUIRE(row.axis[0].theta == env.state().theta);
    REQUIRE(row.axis[0].omega == env.state().omega);
    double a;
    again(env.observation().data(), static_cast<int>(k), &a);
    REQUIRE(row.axis[0].action == a);
    const StepResult& r = env.step(a);
    REQUIRE(row.outcome.axis[0].tau == r.outcome.axis[0].tau);
    REQUIRE(row.outcome.axis[0].disturbance == r.outcome.axis[0].disturbance);
    REQUIRE(row.outcome.axis[0].cop == r.outcome.axis[0].cop);
    REQUIRE(row.outcome.axis[0].com == r.outcome.axis[0].com);
    REQUIRE(row.t == Approx(k * p.dt));
  }
}

TEST_CASE("simulate with given noise, and stopping on a fall", "[simulate]") {
  Params p;
  const Model model(p);
  std::vector<double> xi(500, 0.0), actions(500, 0.0);
  Rng rng(0);
  const State s = model.state_at(0.1, 0.0);
  const Trajectory tr = simulate(model, ActionSequencePolicy{actions.data(), actions.size()}, 500, s, rng, xi.data());
  // No torque, no noise: it falls forward and stops at the first step past theta_max.
  CHECK(tr.terminated);
  CHECK(tr.size() < 500);
  CHECK(tr.final_state.theta > p.theta_max);
  CHECK(tr.rows.back().axis[0].theta <= p.theta_max);
  for (const auto& row : tr.rows) CHECK(row.outcome.axis[0].tau == 0.0);
  const Trajectory all = simulate(model, ActionSequencePolicy{actions.data(), actions.size()}, 500, s, rng,
                                  xi.data(), /*stop_on_fall=*/false);
  CHECK(all.size() == 500);
  CHECK(all.terminated);
}

TEST_CASE("trajectory columns: one list, signals in the middle", "[simulate]") {
  std::vector<std::string> names;
  std::vector<int> axes;
  for_each_column([&](const char* name, int axis, const char* unit, const char* doc, auto) {
    CHECK(std::string(unit).size() > 0);
    CHECK(std::string(doc).size() > 3);
    names.emplace_back(name);
    axes.push_back(axis);
  });
  CHECK(names == std::vector<std::string>{"t", "theta", "omega", "action", "theta_ml", "omega_ml", "action_ml",
                                          "tau_nc", "tau", "disturbance", "tremor", "cop", "com", "tau_nc_ml",
                                          "tau_ml", "disturbance_ml", "cop_ml", "com_ml", "reward"});
  CHECK(axes == std::vector<int>{-1, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, -1});
  std::vector<std::string> signals;
  for_each_signal([&](const char* name, int axis, SignalValue, const char*, const char* doc) {
    signals.emplace_back(name);
    if (axis == 1) CHECK(std::string(doc).rfind("medio-lateral ", 0) == 0);
  });
  CHECK(signals == std::vector<std::string>(names.begin() + 7, names.end() - 1));
  CHECK(static_cast<int>(signals.size()) == kSignalCount);
}
