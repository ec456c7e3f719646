// The checkpoint visitors: what a Saver writes, a Loader reads back into the same fields.
#include <cmath>
#include <filesystem>

#include "run/checkpoint.hpp"
#include "agent/mlp_net.hpp"
#include "pendulum/model/params.hpp"
// c10 defines a CHECK macro of its own (an abort-style log check): Catch's must win.
#undef CHECK
#include <catch2/catch.hpp>

using namespace trainer;

namespace {

// One holder of every kind of field the visitors take.
struct Holder {
  std::int64_t count = 0;
  int small = 0;
  bool flag = false;
  double x = 0.0;
  std::vector<double> grows;
  std::array<float, 3> fixed{};
  torch::Tensor tensor = torch::zeros({2, 2});
  pendulum::Rng rng{1};
  template <class V>
  void visit(V& v) {
    v("count", count);
    v("small", small);
    v("flag", flag);
    v("x", x);
    v("grows", grows);
    v("fixed", std::span(fixed));
    v("tensor", tensor);
    v("rng", rng);
  }
};

}  // namespace

TEST_CASE("a Saver's fields come back through a Loader", "[checkpoint]") {
  const auto path = std::filesystem::temp_directory_path() / "pendulum_test_checkpoint.pt";
  Holder a;
  a.count = -(std::int64_t{1} << 40);
  a.small = 7;
  a.flag = true;
  a.x = 0.1;
  a.grows = {1.5, -2.0, 3e-300};
  a.fixed = {1.0f, 2.0f, 3.0f};
  a.tensor = torch::tensor({1.0f, 2.0f, 3.0f, 4.0f}).reshape({2, 2});
  a.rng.normal();  // leaves a cached Box-Muller draw
  {
    checkpoint::Saver saver;
    a.visit(saver);
    saver.save(path);
  }
  CHECK(!std::filesystem::exists(path.string() + ".tmp"));
  Holder b;
  checkpoint::Loader loader(path);
  b.visit(loader);
  CHECK(b.count == a.count);
  CHECK(b.small == 7);
  CHECK(b.flag);
  CHECK(b.x == 0.1);
  CHECK(b.grows == a.grows);
  CHECK(b.fixed == a.fixed);
  CHECK(torch::equal(b.tensor, a.tensor));
  for (int i = 0; i < 5; ++i) CHECK(b.rng.normal() == a.rng.normal());
  std::filesystem::remove(path);
}

TEST_CASE("checkpointed networks and environments continue identically", "[checkpoint]") {
  const auto path = std::filesystem::temp_directory_path() / "pendulum_test_checkpoint_env.pt";
  torch::manual_seed(4);
  MlpNet net(2, std::vector<int>{8}, 1, "relu", "batch", true, torch::tensor({1.0f, 1.0f}));
  net->forward(torch::randn({16, 2}));  // batch-norm statistics and num_batches_tracked move
  pendulum::Params delayed;  // every term of the state in use: delay lines, efference, noises, disturbance
  delayed.sensory_delay = 0.15;
  delayed.observe_efference = true;
  delayed.sensory_noise_theta = 1e-3;
  delayed.sensory_noise_omega = 1e-2;
  delayed.slow_disturbance = 0.5;
  const pendulum::Params params = GENERATE_COPY(pendulum::Params{}, delayed);
  pendulum::Environment env(params, 3);
  env.reset(3);
  for (int i = 0; i < 23; ++i) env.step(0.1 * std::sin(0.3 * i));  // mid delay line: head != 0
  {
    checkpoint::Saver saver;
    saver("net", *net);
    checkpoint::visit_environment(saver, "env", env);
    saver.save(path);
  }
  torch::manual_seed(5);
  MlpNet other(2, std::vector<int>{8}, 1, "relu", "batch", true, torch::tensor({1.0f, 1.0f}));
  pendulum::Environment copy(params, 99);
  checkpoint::Loader loader(path);
  loader("net", *other);
  checkpoint::visit_environment(loader, "env", copy);
  const auto sa = net->named_buffers(), sb = other->named_buffers();
  for (const auto& item : sa) CHECK(torch::equal(item.value(), sb[item.key()]));
  REQUIRE(copy.observation() == env.observation());
  for (int i = 0; i < 40; ++i) {  // beyond the delay line: what was seen before the save comes back
    const auto ra = env.step(-0.2 + 0.01 * i), rb = copy.step(-0.2 + 0.01 * i);
    CHECK(ra.observation == rb.observation);
    CHECK(ra.outcome.reward == rb.outcome.reward);
  }
  std::filesystem::remove(path);
}
