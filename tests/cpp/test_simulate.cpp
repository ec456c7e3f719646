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

TEST_CASE("a linear controller with an integrator's state is the classical PID", "[simulate][policy]") {
  // The PID as a state space: z[k] = dt * sum of the previous y_theta, so
  // a = -(kp + ki dt) y_theta - kd y_omega - ki z, z[k+1] = z + dt y_theta (all over tau_max).
  const Params p = delayed_model();
  const double mgl = p.mass * p.gravity * p.length;
  const double kp = 1.3 * mgl, kd = 0.4 * mgl, ki = 0.05 * mgl;
  const Model model(p);
  const int obs = p.observation_dim();
  Eigen::MatrixXd F(1, 1), E = Eigen::MatrixXd::Zero(1, obs), H(1, 1), D = Eigen::MatrixXd::Zero(1, obs);
  F(0, 0) = 1.0;
  E(0, 0) = p.dt;
  H(0, 0) = -ki / p.tau_max;
  D(0, 0) = -(kp + ki * p.dt) / p.tau_max;
  D(0, 1) = -kd / p.tau_max;
  Rng rng(5), rng_again(5);
  const State initial = model.initial_state(rng);
  rng_again = rng;
  const Trajectory pid = simulate(model, ClassicalController(kp, kd, ki, p.tau_max, p.dt), 2000, initial, rng);
  LinearController linear(F, E, H, D);  // z[0] = 0: the integral starts empty
  const Trajectory lti = simulate(model, linear, 2000, initial, rng_again);
  REQUIRE(lti.size() == pid.size());
  for (std::size_t k = 0; k < pid.size(); ++k) {
    REQUIRE(lti.rows[k].axis[0].action == Approx(pid.rows[k].axis[0].action).margin(1e-12));
  }
  linear.reset();
  CHECK(linear.z(0) == 0.0);
}

TEST_CASE("a static linear controller is D y, and bad shapes are refused", "[simulate][policy]") {
  Eigen::MatrixXd D(2, 3);
  D << 1, 2, 3, 4, 5, 6;
  LinearController c(Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 3), Eigen::MatrixXd(2, 0), D);
  const double y[3] = {1.0, -1.0, 0.5};
  double a[2];
  c(y, 0, a);
  CHECK(a[0] == Approx(1 - 2 + 1.5));
  CHECK(a[1] == Approx(4 - 5 + 3));
  CHECK_THROWS_WITH(LinearController(Eigen::MatrixXd(1, 1), Eigen::MatrixXd(1, 2), Eigen::MatrixXd(2, 1), D),
                    Catch::Contains("must be [n, n], [n, p], [m, n], [m, p] and [n, p]"));
}

TEST_CASE("a linear controller's state starts at Z y[0]", "[simulate][policy]") {
  // One state that holds the first observation's y0 and then decays: a = z.
  Eigen::MatrixXd F(1, 1), E = Eigen::MatrixXd::Zero(1, 1), H(1, 1), D = Eigen::MatrixXd::Zero(1, 1), Z(1, 1);
  F << 0.5;
  H << 1.0;
  Z << 2.0;
  LinearController c(F, E, H, D, Z);
  double a;
  const double y0 = 3.0, y1 = 100.0;
  c(&y0, 0, &a);
  CHECK(a == 6.0);
  c(&y1, 1, &a);  // E = 0: later observations do not enter
  CHECK(a == 3.0);
  c.reset();
  c(&y1, 0, &a);
  CHECK(a == 200.0);
}
