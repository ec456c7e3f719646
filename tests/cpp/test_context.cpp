// Domain randomisation with context: the fields' checks, the draws (seeded, uniform or
// log-uniform), the normalised inputs, an odd MLP that leaves the context unmirrored, and the
// policy that appends it.
#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>
#include <string>

#include "pendulum/context.hpp"
#include "pendulum/environment.hpp"
#include "pendulum/learning/mlp_file.hpp"
#include "pendulum/policy.hpp"
#include "pendulum/simulate.hpp"

using namespace pendulum;

namespace {
Context two_fields(const Params& base = {}) {
  return Context({{"stiffness", 4.0, 12.0, false}, {"noise_amplitude", 0.1, 10.0, true}}, base);
}

std::string error_of(std::vector<ContextField> fields, const Params& base = {}) {
  try {
    Context c(std::move(fields), base);
  } catch (const ContextError& e) {
    return std::string(e.key()) + "[" + std::to_string(e.index()) + "]: " + e.what();
  }
  return "";
}

Mlp random_mlp(int in, bool odd, int mirror_dim, std::uint64_t seed) {
  Rng rng(seed);
  auto layer = [&](int out, int n, Activation a) {
    DenseLayer L;
    L.weight.resize(out, n);
    for (int r = 0; r < out; ++r)
      for (int c = 0; c < n; ++c) L.weight(r, c) = rng.normal() * 0.7;
    L.bias.resize(out);
    for (int r = 0; r < out; ++r) L.bias[r] = rng.normal() * 0.3;
    L.activation = a;
    return L;
  };
  return Mlp({layer(16, in, Activation::relu), layer(1, 16, Activation::tanh)}, {}, {}, {}, odd, mirror_dim);
}
}  // namespace

TEST_CASE("context fields are real-valued model fields with valid ranges", "[context]") {
  CHECK(error_of({{"stiffness", 4.0, 12.0, false}}).empty());
  CHECK(error_of({{"stifness", 4.0, 12.0, false}}) == "fields[0]: 'stifness' is not a model field");
  CHECK(error_of({{"max_steps", 10, 20, false}}).find("not a real-valued") != std::string::npos);
  CHECK(error_of({{"observe_efference", 0, 1, false}}).find("not a real-valued") != std::string::npos);
  CHECK(error_of({{"damping", 1, 2, false}, {"damping", 1, 3, false}}) == "fields[1]: 'damping' is given twice");
  CHECK(error_of({{"damping", 2, 1, false}}).rfind("high[0]", 0) == 0);
  CHECK(error_of({{"damping", -1, 1, false}}).rfind("low[0]", 0) == 0);
  CHECK(error_of({{"filter_factor", 0.5, 1.5, false}}).rfind("high[0]", 0) == 0);
  CHECK(error_of({{"damping", 0, 1, true}}) == "low[0]: 0 must be > 0 on a log scale");
  Params efference;
  efference.sensory_delay = 0.1;
  efference.observe_efference = true;
  CHECK(error_of({{"sensory_delay", 0.1, 0.2, false}}, efference).find("efference") != std::string::npos);
  CHECK(error_of({{"sensory_delay", 0.1, 0.2, false}}).empty());  // without it the observation keeps its length
}

TEST_CASE("context draws follow the seed and stay in their ranges", "[context]") {
  const Context c = two_fields();
  Rng a(5), b(5), other(6);
  double x[2], y[2], z[2];
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    c.sample(a, x);
    c.sample(b, y);
    c.sample(other, z);
    CHECK(x[0] == y[0]);
    CHECK(x[1] == y[1]);
    differs = differs || x[0] != z[0];
    CHECK((x[0] >= 4.0 && x[0] <= 12.0));
    CHECK((x[1] >= 0.1 && x[1] <= 10.0));
  }
  CHECK(differs);
}

TEST_CASE("context draws are uniform, or uniform in log", "[context]") {
  const Context c = two_fields();
  Rng rng(1);
  const int n = 40000, bins = 10;
  std::vector<int> lin(bins), log(bins);
  double x[2];
  for (int i = 0; i < n; ++i) {
    c.sample(rng, x);
    lin[std::min(bins - 1, static_cast<int>((x[0] - 4.0) / 8.0 * bins))]++;
    log[std::min(bins - 1, static_cast<int>(std::log(x[1] / 0.1) / std::log(100.0) * bins))]++;
  }
  // Chi-square over 10 equal bins, 9 degrees of freedom: above 27.9 with probability 0.001.
  auto chi2 = [&](const std::vector<int>& counts) {
    double s = 0.0;
    for (int k : counts) s += (k - n / bins) * (k - n / bins) / static_cast<double>(n / bins);
    return s;
  };
  CHECK(chi2(lin) < 27.9);
  CHECK(chi2(log) < 27.9);
  // and the log field is not uniform on the linear scale: its lowest tenth holds half the draws
  Rng again(1);
  int low_tenth = 0;
  for (int i = 0; i < n; ++i) {
    c.sample(again, x);
    low_tenth += x[1] < 0.1 + 0.99;
  }
  CHECK(low_tenth > n * 45 / 100);  // 52% in log; a linear draw would put 10% there
}

TEST_CASE("context inputs are the values normalised to [-1, 1]", "[context]") {
  const Context c = two_fields();
  Params p;
  p.stiffness = 4.0;
  p.noise_amplitude = 10.0;
  std::vector<double> in = c.inputs(p);
  CHECK(in[0] == -1.0);
  CHECK(in[1] == Approx(1.0).margin(1e-15));
  p.stiffness = 10.0;
  p.noise_amplitude = 1.0;  // the geometric midpoint
  in = c.inputs(p);
  CHECK(in[0] == Approx(0.5));
  CHECK(in[1] == Approx(0.0).margin(1e-15));
  const double values[2] = {6.0, 0.5};
  const Params q = c.apply(p, values);
  CHECK(q.stiffness == 6.0);
  CHECK(q.noise_amplitude == 0.5);
  CHECK(q.damping == p.damping);
  CHECK(c.values(q) == std::vector<double>{6.0, 0.5});
  CHECK_NOTHROW(c.check_inside(q, "x"));
  p.stiffness = 13.0;
  CHECK_THROWS_AS(c.check_inside(p, "x"), ContextError);
}

TEST_CASE("an odd MLP with mirror_dim mirrors the observation and not the context", "[context][mlp]") {
  const Mlp net = random_mlp(4, true, 2, 3);
  const double s[4] = {0.3, -0.7, 0.4, -0.9}, mirrored[4] = {-0.3, 0.7, 0.4, -0.9}, all[4] = {-0.3, 0.7, -0.4, 0.9};
  const double a = net.forward_scalar(s);
  CHECK(net.forward_scalar(mirrored) == Approx(-a).margin(1e-15));
  CHECK(std::abs(net.forward_scalar(all) + a) > 1e-3);  // the full mirror is not a symmetry of it
  const double upright[4] = {0.0, 0.0, 0.4, -0.9};
  CHECK(net.forward_scalar(upright) == 0.0);  // no torque upright, whatever the context
  // The file keeps it; a fully mirrored MLP's file has no mirror_inputs line (unchanged format).
  std::stringstream file, plain;
  write_mlp(file, net);
  CHECK(file.str().find("mirror_inputs 2\n") != std::string::npos);
  const Mlp back = read_mlp(file);
  CHECK(back.mirror_dim() == 2);
  CHECK(back.forward_scalar(s) == a);
  write_mlp(plain, random_mlp(4, true, -1, 3));
  CHECK(plain.str().find("mirror_inputs") == std::string::npos);
  CHECK(read_mlp(plain).mirror_dim() == 4);
  CHECK_THROWS_AS(random_mlp(4, true, 5, 3), std::invalid_argument);
}

TEST_CASE("a context policy feeds the actor the observation and then the context", "[context][policy]") {
  const Mlp net = random_mlp(4, true, 2, 4);
  const ContextPolicy policy(&net, {0.25, -0.5});
  CHECK(policy.observation_dim() == 2);
  const double obs[2] = {0.01, -0.02}, full[4] = {0.01, -0.02, 0.25, -0.5};
  double a;
  policy(obs, 0, &a);
  CHECK(a == net.forward_scalar(full));
  CHECK_THROWS_AS(ContextPolicy(&net, {1.0, 2.0, 3.0, 4.0}), std::invalid_argument);
  // Its simulation equals one that builds the input by hand.
  const Model model{};
  Rng r1(2), r2(2);
  const Trajectory t1 = simulate(model, policy, 300, model.initial_state(r1), r1);
  const Trajectory t2 = simulate(model, [&](const double* o, int, double* out) {
    const double x[4] = {o[0], o[1], 0.25, -0.5};
    net.forward(x, out);
  }, 300, model.initial_state(r2), r2);
  REQUIRE(t1.size() == t2.size());
  for (std::size_t k = 0; k < t1.size(); ++k) CHECK(t1.rows[k].axis[0].action == t2.rows[k].axis[0].action);
}

TEST_CASE("an environment takes another model of the same observation", "[context][environment]") {
  Params p;
  Environment env(p, 3);
  Params q = p;
  q.stiffness = 100.0;
  q.slow_disturbance = 0.5;  // one more draw per step
  env.set_params(q);
  CHECK(env.params().stiffness == 100.0);
  CHECK(env.model().noise_dim() == 2);
  env.reset(3);
  CHECK_NOTHROW(env.step(0.1));
  Params longer = p;
  longer.observe_torque = true;
  CHECK_THROWS_AS(env.set_params(longer), std::invalid_argument);
}
