#include <catch2/catch.hpp>
#include <cmath>

#include "pendulum/learning/mlp.hpp"

using namespace pendulum;

TEST_CASE("MLP forward pass matches a hand computation", "[mlp]") {
  DenseLayer h;
  h.weight.resize(3, 2);
  h.weight << 1.0, -2.0, 0.5, 0.25, -1.0, 1.0;
  h.bias.resize(3);
  h.bias << 0.1, -0.2, 0.3;
  h.activation = Activation::relu;
  DenseLayer o;
  o.weight.resize(1, 3);
  o.weight << 0.7, -0.4, 1.1;
  o.bias.resize(1);
  o.bias << -0.05;
  o.activation = Activation::tanh;
  Eigen::VectorXd offset(2), scale(2), out_scale(1);
  offset << 0.01, -0.02;
  scale << 10.0, 2.0;
  out_scale << 0.5;
  const Mlp net({h, o}, offset, scale, out_scale);
  const double obs[2] = {0.03, 0.1};
  const double x0 = (0.03 - 0.01) * 10.0, x1 = (0.1 + 0.02) * 2.0;
  const double h0 = std::max(0.0, 1.0 * x0 - 2.0 * x1 + 0.1);
  const double h1 = std::max(0.0, 0.5 * x0 + 0.25 * x1 - 0.2);
  const double h2 = std::max(0.0, -1.0 * x0 + 1.0 * x1 + 0.3);
  const double expected = 0.5 * std::tanh(0.7 * h0 - 0.4 * h1 + 1.1 * h2 - 0.05);
  CHECK(net.forward_scalar(obs) == Approx(expected).epsilon(1e-14));
  CHECK(net.input_dim() == 2);
  CHECK(net.output_dim() == 1);
}

TEST_CASE("layer norm normalizes before the activation", "[mlp]") {
  DenseLayer L;
  L.weight = Eigen::MatrixXd::Identity(3, 3);
  L.bias = Eigen::VectorXd::Zero(3);
  L.norm_gain = Eigen::Vector3d(1.0, 2.0, 1.0);
  L.norm_bias = Eigen::Vector3d(0.0, 0.0, 0.5);
  L.norm_eps = 0.0;
  const Mlp net({L});
  const double x[3] = {1.0, 2.0, 6.0};
  double y[3];
  net.forward(x, y);
  const double mean = 3.0, sd = std::sqrt((4.0 + 1.0 + 9.0) / 3.0);
  CHECK(y[0] == Approx((1 - mean) / sd));
  CHECK(y[1] == Approx(2.0 * (2 - mean) / sd));
  CHECK(y[2] == Approx((6 - mean) / sd + 0.5));
}

TEST_CASE("activations", "[mlp]") {
  for (auto [name, f] : std::initializer_list<std::pair<const char*, double (*)(double)>>{
           {"identity", [](double x) { return x; }},
           {"relu", [](double x) { return std::max(0.0, x); }},
           {"tanh", [](double x) { return std::tanh(x); }},
           {"elu", [](double x) { return x > 0 ? x : std::exp(x) - 1; }},
           {"leaky_relu", [](double x) { return x > 0 ? x : 0.01 * x; }},
           {"sigmoid", [](double x) { return 1 / (1 + std::exp(-x)); }}}) {
    DenseLayer L;
    L.weight = Eigen::MatrixXd::Identity(1, 1);
    L.bias = Eigen::VectorXd::Zero(1);
    L.activation = activation_from_name(name);
    CHECK(std::string(activation_name(L.activation)) == name);
    const Mlp net({L});
    for (double x : {-1.5, -0.1, 0.0, 0.7, 3.0}) CHECK(net.forward_scalar(&x) == Approx(f(x)));
  }
  CHECK_THROWS_WITH(activation_from_name("swish"), Catch::Contains("swish"));
}

TEST_CASE("inconsistent shapes are rejected", "[mlp]") {
  DenseLayer a;
  a.weight = Eigen::MatrixXd::Ones(4, 2);
  a.bias = Eigen::VectorXd::Zero(4);
  DenseLayer b;
  b.weight = Eigen::MatrixXd::Ones(1, 3);
  b.bias = Eigen::VectorXd::Zero(1);
  CHECK_THROWS_WITH(Mlp({a, b}), Catch::Contains("layer 1"));
  DenseLayer c = a;
  c.bias = Eigen::VectorXd::Zero(3);
  CHECK_THROWS_WITH(Mlp({c}), Catch::Contains("bias"));
  CHECK_THROWS(Mlp(std::vector<DenseLayer>{}));
  CHECK_THROWS_WITH(Mlp({a}, Eigen::VectorXd::Zero(3)), Catch::Contains("input_offset"));
}

TEST_CASE("an odd MLP is antisymmetric and equals (f(x) - f(-x)) / 2", "[mlp]") {
  DenseLayer h;
  h.weight = Eigen::MatrixXd::Random(6, 2);
  h.bias = Eigen::VectorXd::Random(6);
  h.activation = Activation::relu;
  DenseLayer o;
  o.weight = Eigen::MatrixXd::Random(1, 6);
  o.bias = Eigen::VectorXd::Random(1);
  o.activation = Activation::tanh;
  const Mlp plain({h, o}), odd({h, o}, {}, {}, {}, true);
  for (double th : {-0.2, 0.0, 0.03, 0.5}) {
    const double x[2] = {th, 0.7 * th - 0.1}, mx[2] = {-x[0], -x[1]};
    CHECK(odd.forward_scalar(x) == Approx(0.5 * (plain.forward_scalar(x) - plain.forward_scalar(mx))));
    CHECK(odd.forward_scalar(mx) == Approx(-odd.forward_scalar(x)));
  }
  const double zero[2] = {0.0, 0.0};
  CHECK(odd.forward_scalar(zero) == 0.0);
}
