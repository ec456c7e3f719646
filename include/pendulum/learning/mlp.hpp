// Policy inference without libtorch: a dense MLP forward pass in Eigen.
//   x_0 = (obs - input_offset) .* input_scale
//   x_{j+1} = act_j(LN_j(W_j x_j + b_j))        (LN_j optional layer norm)
//   action = output_scale .* x_L
// An odd MLP evaluates (f(obs) - f(-obs)) / 2 instead of f(obs): it is antisymmetric,
// pi(-s) = -pi(s), the mirror symmetry of a body that may lean either way (Yu, Turk & Liu
// 2018, "Learning symmetric and low-energy locomotion", made exact by construction).
// With mirror_dim k below the input size, only the first k inputs change sign in f(-obs): the
// rest (a context policy's parameters, context.hpp) are not mirrored, so pi(-s, c) = -pi(s, c).
// With odd_axes A = 2 (the two-axis model, Params::ml_axis) the mirrored inputs are A equal
// blocks, one per axis, and output j belongs to axis j: the symmetry holds per axis,
// pi_j(M_i s) = (i == j ? -1 : 1) pi_j(s) for M_i flipping block i, by averaging over the 2^A
// sign patterns g: pi_j(s) = 2^-A sum_g sign_j(g) f_j(g s).
// This is the in-memory form of a trained actor; the trainer writes its weights in a
// file that fills it.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace pendulum {

enum class Activation { identity, relu, tanh, elu, leaky_relu, sigmoid };

inline Activation activation_from_name(const std::string& name) {
  if (name == "identity" || name == "linear" || name == "none") return Activation::identity;
  if (name == "relu") return Activation::relu;
  if (name == "tanh") return Activation::tanh;
  if (name == "elu") return Activation::elu;
  if (name == "leaky_relu") return Activation::leaky_relu;
  if (name == "sigmoid") return Activation::sigmoid;
  throw std::invalid_argument("unknown activation '" + name +
                              "' (known: identity, relu, tanh, elu, leaky_relu, sigmoid)");
}

inline const char* activation_name(Activation a) {
  switch (a) {
    case Activation::identity: return "identity";
    case Activation::relu: return "relu";
    case Activation::tanh: return "tanh";
    case Activation::elu: return "elu";
    case Activation::leaky_relu: return "leaky_relu";
    case Activation::sigmoid: return "sigmoid";
  }
  return "?";
}

struct DenseLayer {
  Eigen::MatrixXd weight;  // [out, in], as torch.nn.Linear stores it
  Eigen::VectorXd bias;    // [out]
  Activation activation = Activation::identity;
  // Optional layer norm between the affine map and the activation (empty = off).
  Eigen::VectorXd norm_gain;  // [out]
  Eigen::VectorXd norm_bias;  // [out]
  double norm_eps = 1e-5;
  double leaky_slope = 0.01;  // negative slope of leaky_relu

  bool has_norm() const { return norm_gain.size() > 0; }
};

class Mlp {
 public:
  Mlp() = default;
  Mlp(std::vector<DenseLayer> layers, Eigen::VectorXd input_offset = {}, Eigen::VectorXd input_scale = {},
      Eigen::VectorXd output_scale = {}, bool odd = false, int mirror_dim = -1, int odd_axes = 1)
      : layers_(std::move(layers)),
        input_offset_(std::move(input_offset)),
        input_scale_(std::move(input_scale)),
        output_scale_(std::move(output_scale)),
        odd_(odd),
        mirror_dim_(mirror_dim),
        odd_axes_(odd_axes) {
    check();
    if (mirror_dim_ < 0) mirror_dim_ = input_dim();
    if (odd_axes_ != 1 && (odd_axes_ != 2 || output_dim() != odd_axes_ || mirror_dim_ % odd_axes_ != 0)) {
      throw std::invalid_argument("odd_axes " + std::to_string(odd_axes_) + " needs 2 outputs and an even number of "
                                  "mirrored inputs (one block per axis)");
    }
  }

  int input_dim() const { return static_cast<int>(layers_.front().weight.cols()); }
  int output_dim() const { return static_cast<int>(layers_.back().weight.rows()); }
  const std::vector<DenseLayer>& layers() const { return layers_; }
  const Eigen::VectorXd& input_offset() const { return input_offset_; }
  const Eigen::VectorXd& input_scale() const { return input_scale_; }
  const Eigen::VectorXd& output_scale() const { return output_scale_; }
  bool odd() const { return odd_; }
  // The leading inputs an odd MLP mirrors (input_dim() unless some are context).
  int mirror_dim() const { return mirror_dim_; }
  // Axes of the odd symmetry: 1 (pi(-s) = -pi(s)), or 2 (per axis, outputs AP and ML).
  int odd_axes() const { return odd_axes_; }

  // obs: [input_dim]; writes [output_dim] into out.
  void forward(const double* obs, double* out) const {
    x_ = Eigen::Map<const Eigen::VectorXd>(obs, input_dim());
    if (input_offset_.size()) x_ -= input_offset_;
    if (input_scale_.size()) x_.array() *= input_scale_.array();
    if (odd_ && odd_axes_ == 2) {
      const int k = mirror_dim_ / 2;
      Eigen::Vector2d sum = Eigen::Vector2d::Zero();
      for (int g = 0; g < 4; ++g) {  // bit i of g: block i is mirrored
        mirror_ = x_;
        if (g & 1) mirror_.segment(0, k) = -x_.segment(0, k);
        if (g & 2) mirror_.segment(k, k) = -x_.segment(k, k);
        propagate(mirror_);
        sum[0] += (g & 1 ? -0.25 : 0.25) * mirror_[0];
        sum[1] += (g & 2 ? -0.25 : 0.25) * mirror_[1];
      }
      x_ = sum;
    } else if (odd_) {
      mirror_ = -x_;
      if (mirror_dim_ < input_dim()) mirror_.tail(input_dim() - mirror_dim_) = x_.tail(input_dim() - mirror_dim_);
      propagate(x_);
      propagate(mirror_);
      x_ = 0.5 * (x_ - mirror_);
    } else {
      propagate(x_);
    }
    if (output_scale_.size()) x_.array() *= output_scale_.array();
    Eigen::Map<Eigen::VectorXd>(out, output_dim()) = x_;
  }

  double forward_scalar(const double* obs) const {
    double a;
    forward(obs, &a);
    return a;
  }

 private:
  // The layers applied to x in place.
  void propagate(Eigen::VectorXd& x) const {
    for (const auto& layer : layers_) {
      y_.noalias() = layer.weight * x;
      y_ += layer.bias;
      if (layer.has_norm()) {
        const double mean = y_.mean();
        const double var = (y_.array() - mean).square().mean();
        y_ = ((y_.array() - mean) / std::sqrt(var + layer.norm_eps)) * layer.norm_gain.array() +
             layer.norm_bias.array();
      }
      apply(layer, y_);
      x.swap(y_);
    }
  }

  static void apply(const DenseLayer& layer, Eigen::VectorXd& v) {
    switch (layer.activation) {
      case Activation::identity: break;
      case Activation::relu: v = v.cwiseMax(0.0); break;
      case Activation::tanh: v = v.array().tanh(); break;
      case Activation::elu: v = (v.array() > 0).select(v.array(), v.array().exp() - 1.0); break;
      case Activation::leaky_relu: v = (v.array() > 0).select(v.array(), layer.leaky_slope * v.array()); break;
      case Activation::sigmoid: v = 1.0 / (1.0 + (-v.array()).exp()); break;
    }
  }

  void check() const {
    if (layers_.empty()) throw std::invalid_argument("an MLP needs at least one layer");
    for (std::size_t j = 0; j < layers_.size(); ++j) {
      const auto& L = layers_[j];
      const std::string where = "layer " + std::to_string(j) + ": ";
      if (L.weight.rows() < 1 || L.weight.cols() < 1) throw std::invalid_argument(where + "empty weight matrix");
      if (L.bias.size() != L.weight.rows()) {
        throw std::invalid_argument(where + "bias has " + std::to_string(L.bias.size()) + " entries, weight has " +
                                    std::to_string(L.weight.rows()) + " rows");
      }
      if (j > 0 && L.weight.cols() != layers_[j - 1].weight.rows()) {
        throw std::invalid_argument(where + "takes " + std::to_string(L.weight.cols()) +
                                    " inputs but the previous layer gives " +
                                    std::to_string(layers_[j - 1].weight.rows()));
      }
      if (L.has_norm() && (L.norm_gain.size() != L.weight.rows() || L.norm_bias.size() != L.weight.rows())) {
        throw std::invalid_argument(where + "layer-norm gain and bias must have one entry per output");
      }
      if (!L.weight.allFinite() || !L.bias.allFinite()) throw std::invalid_argument(where + "non-finite weights");
    }
    auto check_vec = [&](const Eigen::VectorXd& v, long n, const char* name) {
      if (v.size() && v.size() != n) {
        throw std::invalid_argument(std::string(name) + " has " + std::to_string(v.size()) + " entries, expected " +
                                    std::to_string(n));
      }
    };
    check_vec(input_offset_, input_dim(), "input_offset");
    check_vec(input_scale_, input_dim(), "input_scale");
    check_vec(output_scale_, output_dim(), "output_scale");
    if (mirror_dim_ > input_dim()) {
      throw std::invalid_argument("mirror_dim " + std::to_string(mirror_dim_) + " exceeds the " +
                                  std::to_string(input_dim()) + " inputs");
    }
  }

  std::vector<DenseLayer> layers_;
  Eigen::VectorXd input_offset_, input_scale_, output_scale_;
  bool odd_ = false;
  int mirror_dim_ = -1;
  int odd_axes_ = 1;
  mutable Eigen::VectorXd x_, y_, mirror_;  // workspace: forward() allocates only on first use
};

}  // namespace pendulum
