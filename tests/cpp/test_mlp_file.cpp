#include <catch2/catch.hpp>
#include <sstream>

#include "pendulum/learning/mlp_file.hpp"

using namespace pendulum;

namespace {
Mlp sample_net() {
  DenseLayer a;
  a.weight = Eigen::MatrixXd::Random(5, 2);
  a.bias = Eigen::VectorXd::Random(5);
  a.activation = Activation::relu;
  a.norm_gain = Eigen::VectorXd::Random(5);
  a.norm_bias = Eigen::VectorXd::Random(5);
  DenseLayer b;
  b.weight = Eigen::MatrixXd::Random(1, 5) / 3.0;
  b.bias = Eigen::VectorXd::Random(1);
  b.activation = Activation::tanh;
  return Mlp({a, b}, Eigen::Vector2d(0.1, -0.2), Eigen::Vector2d(10.0, 2.0), {}, true);
}
}  // namespace

TEST_CASE("actor files round-trip exactly", "[mlp_file]") {
  const Mlp net = sample_net();
  std::stringstream ss;
  write_mlp(ss, net);
  const Mlp back = read_mlp(ss);
  REQUIRE(back.layers().size() == 2);
  CHECK(back.layers()[0].weight == net.layers()[0].weight);
  CHECK(back.layers()[0].norm_gain == net.layers()[0].norm_gain);
  CHECK(back.input_scale() == net.input_scale());
  CHECK(back.output_scale().size() == 0);
  CHECK(back.odd());
  for (double th : {-0.1, 0.0, 0.05}) {
    const double obs[2] = {th, -th * 3};
    CHECK(back.forward_scalar(obs) == net.forward_scalar(obs));
  }
}

TEST_CASE("malformed actor files are reported with the problem", "[mlp_file]") {
  auto error_of = [](const std::string& text) {
    std::stringstream ss(text);
    try {
      read_mlp(ss, "x.txt");
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK_THAT(error_of("nonsense"), Catch::Contains("x.txt") && Catch::Contains("pendulum-mlp"));
  CHECK_THAT(error_of("pendulum-mlp 2"), Catch::Contains("version 2"));
  CHECK_THAT(error_of("pendulum-mlp 1\ninput_offset 0\ninput_scale 0\noutput_scale 0\nodd 0\nlayers 1\nlayer 1 2 relu 0\n1 2"),
             Catch::Contains("end of file"));
  CHECK_THAT(error_of("pendulum-mlp 1\ninput_offset 0\ninput_scale 0\noutput_scale 0\nodd 0\nlayers 1\nlayer 1 2 swish 0\n"),
             Catch::Contains("swish"));
  CHECK_THAT(error_of("pendulum-mlp 1\ninput_offset 0\ninput_scale 0\noutput_scale 0\nodd 0\nlayers 1\nlayer 1 2 relu 0\n1 x 3"),
             Catch::Contains("bad number 'x'"));
  CHECK_THAT(error_of("pendulum-mlp 1\ninput_offset 3 0 0 0\ninput_scale 0\noutput_scale 0\nodd 0\nlayers 1\nlayer 1 2 relu 0\n1 2 3"),
             Catch::Contains("input_offset"));
  CHECK_THROWS_WITH(load_mlp("/nonexistent/actor.txt"), Catch::Contains("/nonexistent/actor.txt"));
}
