// The actor started as a static linear policy (train.init_gain) and critic-only updates
// (train.actor_starts): the start is the policy tanh(2 K x) / 2 exactly, whose gain at
// upright is K; critic-only updates leave the actor as it was.
#include <cmath>

#include "agent/agent.hpp"
#include "support/random_batch.hpp"
// c10 defines a CHECK macro of its own (an abort-style log check): Catch's must win.
#undef CHECK
#include <catch2/catch.hpp>

using namespace trainer;

namespace {

// The start's closed form, action a: tanh(2 K_a . x) / 2 (the odd part of tanh(2 relu(K_a . x))).
double expected_action(const Eigen::MatrixXd& k, const std::vector<double>& x, int a) {
  double g = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) g += k(a, static_cast<Eigen::Index>(i)) * x[i];
  return std::tanh(2.0 * g) / 2.0;
}

double worst_against_closed_form(const pendulum::Mlp& actor, const Eigen::MatrixXd& k, int in, int out) {
  pendulum::Rng rng(3);
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> x(in), action(out);
    for (auto& v : x) v = (trial < 100 ? 0.01 : 0.3) * rng.normal();  // near upright, and far into tanh
    actor.forward(x.data(), action.data());
    for (int a = 0; a < out; ++a) worst = std::max(worst, std::abs(action[a] - expected_action(k, x, a)));
  }
  return worst;
}

}  // namespace

TEST_CASE("a linear start is tanh(2 K x) / 2 with relu, and has gain K at upright with elu and leaky relu",
          "[linear_start]") {
  torch::set_num_threads(1);
  Eigen::MatrixXd k(1, 4);
  k << -6.2, -2.5, -0.4, 0.06;
  const auto scale = torch::tensor({20.0f, 5.0f, 1.0f, 0.5f});
  torch::manual_seed(5);
  MlpNet relu(4, std::vector<int>{16, 8}, 1, "relu", "none", true, scale, true);
  relu->embed_linear(k);
  const double worst = worst_against_closed_form(relu->to_core(), k, 4, 1);
  INFO("relu: worst |pi(x) - tanh(2 K x) / 2| = " << worst);
  CHECK(worst < 1e-6);
  for (const char* activation : {"elu", "leaky_relu"}) {
    MlpNet net(4, std::vector<int>{16, 8}, 1, activation, "none", true, scale, true);
    net->embed_linear(k);
    const pendulum::Mlp actor = net->to_core();
    for (int i = 0; i < 4; ++i) {  // central differences at x = 0
      const double h = 1e-4;
      std::vector<double> up(4, 0.0), down(4, 0.0);
      up[static_cast<std::size_t>(i)] = h;
      down[static_cast<std::size_t>(i)] = -h;
      const double slope = (actor.forward_scalar(up.data()) - actor.forward_scalar(down.data())) / (2 * h);
      INFO(activation << ", entry " << i);
      CHECK(slope == Approx(k(0, i)).epsilon(1e-3).margin(1e-6));
    }
  }
}

TEST_CASE("a linear start per axis: two actions, odd per axis, an unmirrored context input", "[linear_start]") {
  torch::set_num_threads(1);
  torch::manual_seed(6);
  // [theta, omega] per axis, then one context input: mirror_dim 4, odd per axis.
  MlpNet net(5, std::vector<int>{16, 16}, 2, "relu", "none", true, torch::tensor({20.0f, 5.0f, 20.0f, 5.0f, 1.0f}),
             true, 4, 2);
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(2, 5);
  k(0, 0) = -5.0;
  k(0, 1) = -1.5;
  k(1, 2) = -0.8;
  k(1, 3) = -0.3;
  net->embed_linear(k);
  const double worst = worst_against_closed_form(net->to_core(), k, 5, 2);
  INFO("worst |pi(x) - tanh(2 K x) / 2| = " << worst);
  CHECK(worst < 1e-6);
}

TEST_CASE("a linear start refuses networks it cannot make linear", "[linear_start]") {
  const auto scale = torch::ones({3});
  const Eigen::MatrixXd k = Eigen::MatrixXd::Constant(1, 3, -1.0);
  MlpNet tanh_net(3, std::vector<int>{8}, 1, "tanh", "none", true, scale, true);
  CHECK_THROWS_AS(tanh_net->embed_linear(k), std::invalid_argument);
  MlpNet normed(3, std::vector<int>{8}, 1, "relu", "layer", true, scale, true);
  CHECK_THROWS_AS(normed->embed_linear(k), std::invalid_argument);
  MlpNet not_odd(3, std::vector<int>{8}, 1, "relu", "none", true, scale, false);
  CHECK_THROWS_AS(not_odd->embed_linear(k), std::invalid_argument);
  MlpNet good(3, std::vector<int>{8}, 1, "relu", "none", true, scale, true);
  CHECK_THROWS_AS(good->embed_linear(Eigen::MatrixXd::Constant(1, 2, -1.0)), std::invalid_argument);
  MlpNet narrow(3, std::vector<int>{1}, 2, "relu", "none", true, scale, true, 2, 1);
  CHECK_THROWS_AS(narrow->embed_linear(Eigen::MatrixXd::Constant(2, 3, -1.0)), std::invalid_argument);
}

TEST_CASE("the agent's linear start: the exported actor and its target, and a gain of the wrong size",
          "[linear_start]") {
  torch::set_num_threads(1);
  Config c;  // the default agent: odd relu actor, efference copy off
  const int n = c.env.observation_dim();
  std::vector<double> gain(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) gain[static_cast<std::size_t>(i)] = -1.0 / (1 + i);
  torch::manual_seed(2);
  Agent agent(c, n);
  agent.start_linear(gain, n);
  const Eigen::MatrixXd k = Eigen::Map<const Eigen::MatrixXd>(gain.data(), 1, n);
  CHECK(worst_against_closed_form(agent.export_actor(), k, n, 1) < 1e-6);
  CHECK_THROWS_AS(agent.start_linear(std::vector<double>(static_cast<std::size_t>(n + 1), -1.0), n),
                  std::invalid_argument);
}

TEST_CASE("critic-only updates leave the actor as it was and train the critic", "[linear_start]") {
  torch::set_num_threads(1);
  Config c;
  c.agent.algorithm = "td3";
  c.agent.policy_delay = 1;
  const int n = c.env.observation_dim();
  torch::manual_seed(3);
  Agent agent(c, n);
  std::vector<torch::Tensor> actor_before, critic_before;
  for (const auto& p : agent.actor()->parameters()) actor_before.push_back(p.detach().clone());
  pendulum::Rng data(1), rng(4);
  const auto batch = pendulum_test::random_batch(64, n, data);
  const double loss_first = agent.update(batch, rng, nullptr, false).critic_loss;
  double loss = loss_first;
  for (int k = 0; k < 30; ++k) {
    const UpdateStats s = agent.update(batch, rng, nullptr, false);
    CHECK_FALSE(s.actor_updated);
    loss = s.critic_loss;
  }
  const auto after = agent.actor()->parameters();
  for (std::size_t i = 0; i < after.size(); ++i) CHECK(torch::equal(after[i], actor_before[i]));
  CHECK(loss < loss_first);  // the critic learnt the fixed batch
  CHECK(agent.update(batch, rng, nullptr, true).actor_updated);
}
