// The hand-derived gradients (src/agent/backprop.hpp) against autograd on the same losses.
#include "agent/agent.hpp"
#include "agent/backprop.hpp"
#include "support/random_batch.hpp"
// c10 defines a CHECK macro of its own (an abort-style log check): Catch's must win.
#undef CHECK
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <type_traits>

using namespace trainer;

namespace {

pendulum::TransitionBatch random_batch(std::size_t n, int obs_dim, std::uint64_t seed, int action_dim = 1) {
  pendulum::Rng rng(seed);
  return pendulum_test::random_batch(n, obs_dim, rng, action_dim);
}

// Networks away from their near-zero initial output layer, so every term matters.
void randomise(Agent& agent) {
  torch::NoGradGuard no_grad;
  for (auto& p : agent.actor()->parameters()) p.normal_(0, 0.4);
}

double worst_relative(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    REQUIRE(a[i].sizes() == b[i].sizes());
    const double scale = b[i].abs().max().item<double>() + 1e-12;
    worst = std::max(worst, (a[i] - b[i]).abs().max().item<double>() / scale);
  }
  return worst;
}

void check_gradients(Config c) {
  torch::set_num_threads(1);
  torch::manual_seed(11);
  const int obs_dim = c.env.observation_dim() + static_cast<int>(c.context.fields.size());
  Agent agent(c, obs_dim);
  REQUIRE(agent.backprop() == Backprop::hand_derived);
  REQUIRE(agent.actor_obs_dim() == obs_dim);
  randomise(agent);
  const auto batch = random_batch(256, agent.replay_obs_dim(), 5, agent.action_dim());

  pendulum::Rng rng_hand(9), rng_auto(9);
  std::vector<double> td_hand, td_auto;
  const double loss_hand = agent.critic_gradients(batch, rng_hand, Backprop::hand_derived, &td_hand);
  std::vector<torch::Tensor> critic_hand;
  for (const auto& g : agent.critic_grads()) critic_hand.push_back(g.clone());
  const double loss_auto = agent.critic_gradients(batch, rng_auto, Backprop::autograd, &td_auto);
  CHECK(loss_hand == Approx(loss_auto).epsilon(1e-5));
  const double critic_err = worst_relative(critic_hand, agent.critic_grads());
  INFO("critic: worst |hand - autograd| / max|autograd| = " << critic_err);
  CHECK(critic_err < 1e-4);
  REQUIRE(td_hand.size() == td_auto.size());
  for (std::size_t i = 0; i < td_hand.size(); ++i) CHECK(td_hand[i] == Approx(td_auto[i]).margin(1e-6));

  const double actor_hand = agent.actor_gradients(batch, rng_hand, Backprop::hand_derived);
  std::vector<torch::Tensor> grads_hand;
  for (const auto& g : agent.actor_grads()) grads_hand.push_back(g.clone());
  const double actor_auto = agent.actor_gradients(batch, rng_auto, Backprop::autograd);
  CHECK(actor_hand == Approx(actor_auto).epsilon(1e-5));
  const double actor_err = worst_relative(grads_hand, agent.actor_grads());
  INFO("actor: worst |hand - autograd| / max|autograd| = " << actor_err);
  CHECK(actor_err < 1e-4);
  // the gradients are not trivially zero
  for (const auto& g : agent.actor_grads()) CHECK(g.abs().max().item<double>() > 0.0);
}

}  // namespace

TEST_CASE("hand-derived gradients match autograd: plain DDPG", "[backprop]") {
  Config c;
  c.agent.odd_actor = false;
  c.agent.smooth_temporal = 0.0;
  c.agent.smooth_spatial = 0.0;
  check_gradients(c);
}

TEST_CASE("hand-derived gradients match autograd: default agent (odd actor, CAPS)", "[backprop]") {
  check_gradients(Config{});
}

TEST_CASE("hand-derived gradients match autograd: TD3, tanh, observed torque", "[backprop]") {
  Config c;
  c.agent.algorithm = "td3";
  c.agent.activation = "tanh";
  c.agent.smooth_temporal = 0.0;  // spatial term alone: the block layout without s'
  c.env.observe_torque = true;
  check_gradients(c);
}

TEST_CASE("hand-derived gradients match autograd: efference copy, asymmetric critic", "[backprop]") {
  Config c;
  c.env.sensory_delay = 0.05;
  c.env.observe_efference = true;
  c.agent.critic_state = true;  // replay rows: 2 + 5 seen values, then 7 of the true state
  REQUIRE(Agent(c, c.env.observation_dim()).replay_obs_dim() == 2 + 5 + kPrivilegedDim);
  check_gradients(c);
  c.agent.algorithm = "td3";
  check_gradients(c);
}

TEST_CASE("hand-derived gradients match autograd: a context policy (unmirrored context inputs)", "[backprop]") {
  Config c;  // the odd actor and both CAPS terms, with two context inputs after the observation
  c.context.fields = {"stiffness", "noise_amplitude"};
  c.context.low = {4.0, 1.0};
  c.context.high = {12.0, 10.0};
  REQUIRE(Agent(c, c.env.observation_dim() + 2).actor()->mirror_dim == 2);
  check_gradients(c);
  c.agent.algorithm = "td3";
  c.env.sensory_delay = 0.05;
  c.env.observe_efference = true;
  check_gradients(c);
}

TEST_CASE("the passes' ELU equals expm1 within 2 ulp", "[backprop]") {
  // Every 97th float from -90 to 0 (the exponent's whole range, below which ELU is -1), the
  // round-to-even boundaries of n = v / ln2 among them by density, and small |v| where a naive
  // exp(v) - 1 would lose its digits.
  int checked = 0;
  for (float v = -90.0f; v < 0.0f; v = std::nextafter(v, 0.0f)) {
    const float ref = static_cast<float>(std::expm1(static_cast<double>(v)));
    const float got = trainer::backprop::elu(v);
    const float ulp = std::nextafter(std::fabs(ref), INFINITY) - std::fabs(ref);
    if (std::fabs(got - ref) > 2.0f * ulp) FAIL("elu(" << v << ") = " << got << ", expm1 " << ref);
    ++checked;
    for (int skip = 0; skip < 96 && v < 0.0f; ++skip) v = std::nextafter(v, 0.0f);
  }
  CHECK(checked > 10000000);
  CHECK(trainer::backprop::elu(1.5f) == 1.5f);
  CHECK(trainer::backprop::elu(-200.0f) == -1.0f);
}

TEST_CASE("hand-derived gradients match autograd: elu and leaky relu", "[backprop]") {
  for (const char* act : {"elu", "leaky_relu"}) {
    Config c;
    c.agent.activation = act;
    c.agent.actor_hidden = {32, 16, 8};
    c.agent.critic_hidden = {48};
    INFO(act);
    check_gradients(c);
  }
}

TEST_CASE("hand-derived gradients match autograd: two axes (two actions, odd per axis)", "[backprop]") {
  Config c;  // the odd actor over the four sign patterns of the AP and ML blocks, both CAPS terms
  c.env.ml_axis = true;
  REQUIRE(Agent(c, c.env.observation_dim()).action_dim() == 2);
  REQUIRE(Agent(c, c.env.observation_dim()).actor()->odd_axes == 2);
  check_gradients(c);
  c.agent.algorithm = "td3";  // the target-smoothing noise per action, the smaller of two critics
  c.env.sensory_delay = 0.05;
  c.env.observe_efference = true;
  check_gradients(c);
  c.agent.critic_state = true;  // both axes' true states
  REQUIRE(Agent(c, c.env.observation_dim()).replay_obs_dim() == c.env.observation_dim() + 2 * kPrivilegedDim);
  check_gradients(c);
  c.agent.critic_state = false;
  c.agent.odd_actor = false;  // a plain actor of two outputs
  c.agent.smooth_temporal = 0.0;
  check_gradients(c);
}

TEST_CASE("hand-derived gradients match autograd: two axes with a context (unmirrored context inputs)", "[backprop]") {
  Config c;
  c.env.ml_axis = true;
  c.context.fields = {"stiffness"};
  c.context.low = {4.0};
  c.context.high = {12.0};
  REQUIRE(Agent(c, c.env.observation_dim() + 1).actor()->mirror_dim == c.env.observation_dim());
  check_gradients(c);
}

TEST_CASE("hand-derived and autograd updates train the same networks", "[backprop]") {
  torch::set_num_threads(1);
  for (bool two_axes : {false, true}) {
    Config c;
    c.agent.algorithm = "td3";
    c.agent.grad_clip = 0.5;  // small enough to act
    c.agent.actor_weight_decay = 1e-3;
    c.env.ml_axis = two_axes;
    const int obs_dim = c.env.observation_dim(), actions = c.env.action_dim();
    auto run = [&](Backprop how) {
      torch::manual_seed(3);
      Agent agent(c, obs_dim);
      agent.set_backprop(how);
      pendulum::Rng rng(4);
      for (int k = 0; k < 20; ++k) agent.update(random_batch(128, obs_dim, 100 + k, actions), rng, nullptr);
      return agent.export_actor();
    };
    const auto hand = run(Backprop::hand_derived), reference = run(Backprop::autograd);
    double worst = 0.0;
    pendulum::Rng probe(8);
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<double> x(obs_dim), a_hand(actions), a_ref(actions);
      for (auto& v : x) v = 0.05 * probe.normal();
      hand.forward(x.data(), a_hand.data());
      reference.forward(x.data(), a_ref.data());
      for (int k = 0; k < actions; ++k) worst = std::max(worst, std::abs(a_hand[k] - a_ref[k]));
    }
    INFO("actions " << actions << ": worst |pi_hand - pi_autograd| after 20 updates = " << worst);
    CHECK(worst < 1e-5);
  }
  Config with_norm;
  with_norm.agent.normalization = "layer";
  torch::manual_seed(3);
  Agent normed(with_norm, 2);
  CHECK(normed.backprop() == Backprop::autograd);
  CHECK_THROWS_AS(normed.set_backprop(Backprop::hand_derived), std::invalid_argument);
}

TEST_CASE("matmul matches at::mm for every transpose, with leading dimensions", "[backprop]") {
  torch::manual_seed(5);
  const bool fallback = GENERATE(false, true);  // sgemm directly (where found), then at::mm
  backprop::disable_direct_blas(fallback);
  if (fallback) CHECK_FALSE(backprop::uses_blas_directly());
  INFO("libtorch's sgemm called directly: " << backprop::uses_blas_directly());
  const std::int64_t m = 37, n = 19, k = 53;
  for (bool ta : {false, true}) {
    for (bool tb : {false, true}) {
      // stored with a padded leading dimension, as a sub-block of a wider buffer
      const auto a_store = torch::randn({ta ? k : m, (ta ? m : k) + 3});
      const auto b_store = torch::randn({tb ? n : k, (tb ? k : n) + 2});
      const auto a = a_store.slice(1, 0, ta ? m : k), b = b_store.slice(1, 0, tb ? k : n);
      const auto expected = at::mm(ta ? a.t() : a, tb ? b.t() : b);
      auto c = torch::full({m, n + 4}, 7.0f);
      backprop::matmul(ta, tb, m, n, k, a_store.data_ptr<float>(), a_store.size(1), b_store.data_ptr<float>(),
                       b_store.size(1), c.data_ptr<float>(), c.size(1));
      INFO("transpose a " << ta << ", b " << tb);
      CHECK(torch::allclose(c.slice(1, 0, n), expected, 1e-5, 1e-4));
      CHECK(torch::all(c.slice(1, n) == 7.0f).item<bool>());  // the padding is untouched
    }
  }
  backprop::disable_direct_blas(false);
}

TEST_CASE("hand-derived gradients match autograd through the at::mm fallback", "[backprop]") {
  backprop::disable_direct_blas(true);
  REQUIRE_FALSE(backprop::uses_blas_directly());
  check_gradients(Config{});
  backprop::disable_direct_blas(false);
}

namespace {

// Takes the first critic from the agent's checkpoint visitor.
struct FirstCritic {
  MlpNetImpl* net = nullptr;
  template <class Name, class T>
  void operator()(const Name& name, T& value) {
    if constexpr (std::is_same_v<T, MlpNetImpl>) {
      if (std::string(name) == "critic1") net = &value;
    }
  }
};

}  // namespace

TEST_CASE("the asymmetric critic reads each axis's true state at the agent's scales, then the actions",
          "[backprop]") {
  Config c;
  c.env.ml_axis = true;
  c.env.sensory_delay = 0.05;
  c.env.observe_efference = true;
  c.agent.algorithm = "td3";
  c.agent.critic_state = true;
  c.agent.obs_scale_theta = 7.0;  // distinct values, so that an entry read at another's scale shows
  c.agent.obs_scale_omega = 3.0;
  c.agent.obs_scale_tau = 0.02;
  c.agent.obs_scale_disturbance = 4.0;
  Agent agent(c, c.env.observation_dim());
  FirstCritic grab;
  agent.visit(grab);
  REQUIRE(grab.net != nullptr);
  const auto scale = grab.net->input_scale;
  // theta, omega, tau, the twitch's stage (a torque), z, and the two sensory-noise draws (unscaled)
  const std::vector<float> axis = {7.0f, 3.0f, 0.02f, 0.02f, 4.0f, 1.0f, 1.0f};
  std::vector<float> tail = axis;
  tail.insert(tail.end(), axis.begin(), axis.end());
  tail.push_back(1.0f);  // the two actions
  tail.push_back(1.0f);
  const auto n = scale.numel();
  REQUIRE(n == c.env.observation_dim() + 2 * kPrivilegedDim + 2);
  for (std::size_t i = 0; i < tail.size(); ++i) {
    INFO("entry " << n - static_cast<std::int64_t>(tail.size()) + static_cast<std::int64_t>(i));
    CHECK(scale[n - static_cast<std::int64_t>(tail.size()) + static_cast<std::int64_t>(i)].item<float>() ==
          Approx(tail[i]).epsilon(1e-6));
  }
  CHECK(grab.net->linears.front()->weight.size(1) == n);
}
