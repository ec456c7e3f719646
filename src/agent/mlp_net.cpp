#include "agent/mlp_net.hpp"

#include <cmath>
#include <stdexcept>

namespace trainer {
namespace {

torch::Tensor activate(pendulum::Activation a, const torch::Tensor& x) {
  switch (a) {
    case pendulum::Activation::relu: return torch::relu(x);
    case pendulum::Activation::tanh: return torch::tanh(x);
    case pendulum::Activation::elu: return torch::elu(x);
    case pendulum::Activation::leaky_relu: return torch::leaky_relu(x, 0.01);
    default: return x;
  }
}

// Parameters are contiguous float32 on the CPU: read them in place, without torch ops
// (the actor is exported after every actor update, for acting).
Eigen::MatrixXd to_matrix(const torch::Tensor& t) {
  TORCH_CHECK(t.is_contiguous() && t.scalar_type() == torch::kFloat && t.dim() == 2, "expected a float matrix");
  return Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
             t.data_ptr<float>(), t.size(0), t.size(1))
      .cast<double>();
}

Eigen::VectorXd to_vector(const torch::Tensor& t) {
  TORCH_CHECK(t.is_contiguous() && t.scalar_type() == torch::kFloat, "expected a float vector");
  return Eigen::Map<const Eigen::VectorXf>(t.data_ptr<float>(), t.numel()).cast<double>();
}

}  // namespace

MlpNetImpl::MlpNetImpl(int in, const std::vector<int>& hidden, int out, const std::string& act,
                       const std::string& normalization, bool tanh_out, torch::Tensor scale, bool odd_,
                       int mirror_dim_, int odd_axes_)
    : activation(pendulum::activation_from_name(act)), tanh_output(tanh_out), odd(odd_),
      mirror_dim(mirror_dim_ < 0 ? in : mirror_dim_), odd_axes(odd_axes_) {
  input_scale = register_buffer("input_scale", scale.to(torch::kFloat).reshape({in}).clone());
  int width = in;
  for (std::size_t j = 0; j < hidden.size(); ++j) {
    linears.push_back(register_module("linear" + std::to_string(j), torch::nn::Linear(width, hidden[j])));
    if (normalization == "layer") {
      layer_norms.push_back(register_module(
          "layer_norm" + std::to_string(j), torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden[j]}))));
    } else if (normalization == "batch") {
      batch_norms.push_back(
          register_module("batch_norm" + std::to_string(j), torch::nn::BatchNorm1d(hidden[j])));
    }
    width = hidden[j];
  }
  linears.push_back(register_module("linear" + std::to_string(hidden.size()), torch::nn::Linear(width, out)));
  // Small final layer (Lillicrap et al. 2016, section 7): initial outputs near zero.
  torch::NoGradGuard no_grad;
  linears.back()->weight.uniform_(-3e-3, 3e-3);
  linears.back()->bias.uniform_(-3e-3, 3e-3);
}

torch::Tensor MlpNetImpl::forward(torch::Tensor x) {
  x = x * input_scale;
  if (!odd) return body(x);
  const auto n = x.size(0);
  if (odd_axes == 2) {  // one pass over the four sign patterns of the two axes' blocks
    const std::int64_t k = mirror_dim / 2;
    auto flip = [&](const torch::Tensor& v, bool first, bool second) {
      return torch::cat({first ? -v.slice(1, 0, k) : v.slice(1, 0, k), second ? -v.slice(1, k, 2 * k) : v.slice(1, k, 2 * k),
                         v.slice(1, 2 * k)}, 1);
    };
    const auto y = body(torch::cat({x, flip(x, true, false), flip(x, false, true), flip(x, true, true)}, 0));
    const auto y0 = y.slice(0, 0, n), y1 = y.slice(0, n, 2 * n), y2 = y.slice(0, 2 * n, 3 * n), y3 = y.slice(0, 3 * n);
    const auto ap = 0.25 * (y0 - y1 + y2 - y3).slice(1, 0, 1);
    const auto ml = 0.25 * (y0 + y1 - y2 - y3).slice(1, 1, 2);
    return torch::cat({ap, ml}, 1);
  }
  // One pass over [x; -x], so batch norm sees both halves as one batch.
  const auto y = body(torch::cat({x, mirror(x)}, 0));
  return 0.5 * (y.slice(0, 0, n) - y.slice(0, n));
}

torch::Tensor MlpNetImpl::mirror(const torch::Tensor& x) const {
  if (mirror_dim == x.size(1)) return -x;
  return torch::cat({-x.slice(1, 0, mirror_dim), x.slice(1, mirror_dim)}, 1);
}

torch::Tensor MlpNetImpl::body(torch::Tensor x) {
  const std::size_t hidden = linears.size() - 1;
  for (std::size_t j = 0; j < hidden; ++j) {
    x = linears[j]->forward(x);
    if (!layer_norms.empty()) x = layer_norms[j]->forward(x);
    if (!batch_norms.empty()) x = batch_norms[j]->forward(x);
    x = activate(activation, x);
  }
  x = linears.back()->forward(x);
  return tanh_output ? torch::tanh(x) : x;
}

void MlpNetImpl::embed_linear(const Eigen::MatrixXd& gain) {
  const auto out = linears.back()->weight.size(0), in = linears.front()->weight.size(1);
  const bool identity_branch = activation == pendulum::Activation::relu || activation == pendulum::Activation::elu ||
                               activation == pendulum::Activation::leaky_relu;
  if (!odd || !tanh_output || !layer_norms.empty() || !batch_norms.empty() || !identity_branch) {
    throw std::invalid_argument(
        "a linear initial policy needs an odd actor (agent.odd_actor), no normalisation (agent.normalization none) "
        "and relu, elu or leaky_relu (agent.activation)");
  }
  if (gain.rows() != out || gain.cols() != in) {
    throw std::invalid_argument("the linear initial policy's gain is " + std::to_string(gain.rows()) + " x " +
                                std::to_string(gain.cols()) + ", the actor's output and input are " +
                                std::to_string(out) + " x " + std::to_string(in));
  }
  for (std::size_t j = 0; j + 1 < linears.size(); ++j) {
    if (linears[j]->weight.size(0) < out) {
      throw std::invalid_argument("a linear initial policy needs every hidden layer at least as wide as the actions");
    }
  }
  torch::NoGradGuard no_grad;
  const auto scale = input_scale.accessor<float, 1>();
  for (std::int64_t a = 0; a < out; ++a) {
    // Unit a of the first layer: relu(gain_a . x), on the scaled input.
    auto first = linears.front()->weight[a];
    for (std::int64_t i = 0; i < in; ++i) first[i] = static_cast<float>(gain(a, i) / scale[i]);
    linears.front()->bias[a] = 0.0f;
    for (std::size_t j = 1; j + 1 < linears.size(); ++j) {  // then passed on unchanged
      linears[j]->weight[a].zero_();
      linears[j]->weight[a][a] = 1.0f;
      linears[j]->bias[a] = 0.0f;
    }
  }
  // Through L hidden layers the carried unit's slope is 1 right of 0 and s^L left of it (s the
  // activation's slope there: relu 0, leaky relu 0.01, elu 1), so the odd part of
  // tanh(c h(g x)) has slope c (1 + s^L) / 2 g at 0: c = 2 / (1 + s^L) makes it g. With relu
  // the odd part is tanh(2 g x) / 2 everywhere.
  const double left_slope = activation == pendulum::Activation::relu ? 0.0
                            : activation == pendulum::Activation::elu ? 1.0
                                                                      : 0.01;
  const double c = 2.0 / (1.0 + std::pow(left_slope, static_cast<double>(linears.size() - 1)));
  linears.back()->weight.zero_();
  linears.back()->bias.zero_();
  for (std::int64_t a = 0; a < out; ++a) linears.back()->weight[a][a] = static_cast<float>(c);
}

pendulum::Mlp MlpNetImpl::to_core() const {
  std::vector<pendulum::DenseLayer> layers;
  for (std::size_t j = 0; j < linears.size(); ++j) {
    pendulum::DenseLayer L;
    L.weight = to_matrix(linears[j]->weight);
    L.bias = to_vector(linears[j]->bias);
    const bool last = j + 1 == linears.size();
    L.activation = last ? (tanh_output ? pendulum::Activation::tanh : pendulum::Activation::identity) : activation;
    if (!last && !layer_norms.empty()) {
      L.norm_gain = to_vector(layer_norms[j]->weight);
      L.norm_bias = to_vector(layer_norms[j]->bias);
      L.norm_eps = layer_norms[j]->options.eps();
    }
    if (!last && !batch_norms.empty()) {  // eval-mode batch norm is affine: fold it in
      const auto& bn = batch_norms[j];
      const Eigen::VectorXd a = to_vector(bn->weight).array() /
                                (to_vector(bn->running_var).array() + bn->options.eps()).sqrt();
      L.weight = a.asDiagonal() * L.weight;
      L.bias = (a.array() * (L.bias - to_vector(bn->running_mean)).array()).matrix() + to_vector(bn->bias);
    }
    layers.push_back(std::move(L));
  }
  return pendulum::Mlp(std::move(layers), {}, to_vector(input_scale), {}, odd, mirror_dim, odd_axes);
}

}  // namespace trainer
