// The core's Eigen MLP must compute what libtorch computes for the same actor (1e-5).
#include <sstream>

#include "agent/agent.hpp"
#include "pendulum/learning/mlp_file.hpp"
// c10 defines a CHECK macro of its own (an abort-style log check): Catch's must win.
#undef CHECK
#include <catch2/catch.hpp>

using namespace trainer;

namespace {
void check_matches(MlpNet& net, int in) {
  torch::set_num_threads(1);  // as the trainer runs: one thread, so the float32 reference is reproducible
  net->eval();
  torch::manual_seed(7);
  const auto x = torch::randn({256, in}) * 0.3;
  const auto expected = net->forward(x).detach().contiguous();
  const pendulum::Mlp core = net->to_core();
  std::stringstream file;
  pendulum::write_mlp(file, core);
  const pendulum::Mlp loaded = pendulum::read_mlp(file);
  const auto xd = x.to(torch::kDouble).contiguous();
  double worst = 0.0;
  for (int i = 0; i < 256; ++i) {
    const double a = core.forward_scalar(xd.data_ptr<double>() + i * in);
    const double b = loaded.forward_scalar(xd.data_ptr<double>() + i * in);
    CHECK(a == b);  // the file round-trips exactly
    worst = std::max(worst, std::abs(a - expected[i][0].item<double>()));
  }
  INFO("worst |eigen - torch| = " << worst);
  CHECK(worst < 1e-5);
}
}  // namespace

TEST_CASE("exported actor matches libtorch: plain MLP", "[export]") {
  torch::manual_seed(1);
  MlpNet net(2, std::vector<int>{64, 64}, 1, "relu", "none", true, torch::tensor({10.0f, 2.0f}));
  {
    torch::NoGradGuard g;
    net->linears.back()->weight.normal_(0, 0.5);  // not the tiny initial layer: a real range
  }
  check_matches(net, 2);
}

TEST_CASE("exported actor matches libtorch: odd, tanh, layer norm", "[export]") {
  torch::manual_seed(2);
  MlpNet net(3, std::vector<int>{32, 16}, 1, "tanh", "layer", true, torch::tensor({10.0f, 2.0f, 0.01f}), true);
  {
    torch::NoGradGuard g;
    for (auto& p : net->parameters()) p.normal_(0, 0.7);
  }
  check_matches(net, 3);
  // and it is odd
  const auto x = torch::randn({8, 3});
  CHECK(torch::allclose(net->forward(x), -net->forward(-x), 1e-6, 1e-6));
}

TEST_CASE("exported actor matches libtorch: odd with unmirrored context inputs", "[export][context]") {
  torch::manual_seed(4);
  MlpNet net(4, std::vector<int>{32, 32}, 1, "relu", "none", true, torch::tensor({10.0f, 2.0f, 1.0f, 1.0f}), true, 2);
  {
    torch::NoGradGuard g;
    for (auto& p : net->parameters()) p.normal_(0, 0.7);
  }
  check_matches(net, 4);
  CHECK(net->to_core().mirror_dim() == 2);
  // odd in the observation at a fixed context, and not in the whole input
  const auto x = torch::randn({8, 4});
  const auto mirrored = torch::cat({-x.slice(1, 0, 2), x.slice(1, 2)}, 1);
  CHECK(torch::allclose(net->forward(x), -net->forward(mirrored), 1e-6, 1e-6));
  CHECK_FALSE(torch::allclose(net->forward(x), -net->forward(-x), 1e-3, 1e-3));
}

TEST_CASE("exported actor matches libtorch: batch norm folded in eval mode", "[export]") {
  torch::manual_seed(3);
  MlpNet net(2, std::vector<int>{64, 64}, 1, "elu", "batch", true, torch::tensor({10.0f, 2.0f}), true);
  net->train();
  for (int i = 0; i < 20; ++i) net->forward(torch::randn({128, 2}) * 0.5 + 0.2);  // running statistics move
  {
    torch::NoGradGuard g;
    for (auto& bn : net->batch_norms) {
      bn->weight.uniform_(0.5, 2.0);
      bn->bias.normal_(0, 0.3);
    }
    net->linears.back()->weight.normal_(0, 0.5);
  }
  check_matches(net, 2);
}
