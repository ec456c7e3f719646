// The actor and critic networks on libtorch: an MLP that exports itself as a core MLP.
// This header includes torch: keep it out of files that do not need it.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "pendulum/learning/mlp.hpp"

namespace trainer {

// Linear -> [LayerNorm | BatchNorm] -> activation per hidden layer; Linear [-> tanh] out.
// Inputs are multiplied by the fixed buffer input_scale first.
class MlpNetImpl : public torch::nn::Module {
 public:
  MlpNetImpl(int in, const std::vector<int>& hidden, int out, const std::string& activation,
             const std::string& normalization, bool tanh_output, torch::Tensor input_scale, bool odd = false,
             int mirror_dim = -1, int odd_axes = 1);
  torch::Tensor forward(torch::Tensor x);

  // The same function as a core MLP (eval-mode batch norm folded into the affine maps).
  pendulum::Mlp to_core() const;

  // Makes the network start as the static linear policy u = gain * x near x = 0 (gain [out, in]
  // on the unscaled input): hidden unit j of every layer carries output j's linear map through
  // the activation's identity branch, and every other unit's output weight is zero, so the rest
  // of the network starts silent and learns from there. With relu the odd network is then
  // exactly tanh(2 gain x) / 2; with elu or leaky relu its slope at 0 is gain. Needs odd,
  // tanh_output, no normalisation, relu/elu/leaky_relu and hidden widths of at least out.
  void embed_linear(const Eigen::MatrixXd& gain);

  std::vector<torch::nn::Linear> linears;
  std::vector<torch::nn::LayerNorm> layer_norms;
  std::vector<torch::nn::BatchNorm1d> batch_norms;
  torch::Tensor input_scale;
  pendulum::Activation activation;
  bool tanh_output;
  bool odd;  // forward(x) = (f(x) - f(-x)) / 2
  int mirror_dim;  // the leading inputs that change sign in f(-x); the rest (context) do not
  int odd_axes;    // 2: the symmetry per axis (pendulum::Mlp), the mirrored inputs one block per axis

 private:
  torch::Tensor body(torch::Tensor x);
  torch::Tensor mirror(const torch::Tensor& x) const;  // -x on the first mirror_dim columns
};
TORCH_MODULE(MlpNet);

}  // namespace trainer
