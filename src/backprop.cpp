#include "backprop.hpp"

namespace trainer::backprop {
namespace {

using pendulum::Activation;

torch::Tensor activate(Activation a, const torch::Tensor& x) {
  switch (a) {
    case Activation::relu: return at::relu(x);
    case Activation::tanh: return at::tanh(x);
    case Activation::elu: return at::elu(x);
    case Activation::leaky_relu: return at::leaky_relu(x, 0.01);
    default: return x;
  }
}

// g * act'(pre-activation), from the activation's output y: each of these is monotone, so
// y alone determines the derivative.
torch::Tensor activation_backward(Activation a, const torch::Tensor& g, const torch::Tensor& y) {
  switch (a) {
    case Activation::relu: return at::threshold_backward(g, y, 0);
    case Activation::tanh: return at::tanh_backward(g, y);
    case Activation::elu: return at::elu_backward(g, 1.0, 1.0, 1.0, /*is_result=*/true, y);
    case Activation::leaky_relu: return at::leaky_relu_backward(g, y, 0.01, /*self_is_result=*/true);
    default: return g;
  }
}

Activation layer_activation(const MlpNetImpl& net, std::size_t j) {
  if (j + 1 < net.linears.size()) return net.activation;
  return net.tanh_output ? Activation::tanh : Activation::identity;
}

}  // namespace

bool supported(const MlpNetImpl& net) { return net.layer_norms.empty() && net.batch_norms.empty(); }

Trace forward(const MlpNetImpl& net, torch::Tensor scaled_input) {
  Trace t;
  t.x.reserve(net.linears.size() + 1);
  t.x.push_back(std::move(scaled_input));
  for (std::size_t j = 0; j < net.linears.size(); ++j) {
    const auto& L = net.linears[j];
    t.x.push_back(activate(layer_activation(net, j), at::addmm(L->bias, t.x.back(), L->weight.t())));
  }
  return t;
}

torch::Tensor backward(const MlpNetImpl& net, const Trace& t, torch::Tensor g, torch::Tensor* param_grads,
                       bool input_grad) {
  for (std::size_t j = net.linears.size(); j-- > 0;) {
    g = activation_backward(layer_activation(net, j), g, t.x[j + 1]);
    if (param_grads) {
      param_grads[2 * j] = at::mm(g.t(), t.x[j]);
      param_grads[2 * j + 1] = at::sum(g, 0);
    }
    if (j > 0 || input_grad) g = at::mm(g, net.linears[j]->weight);
  }
  return input_grad ? g * net.input_scale : torch::Tensor();
}

}  // namespace trainer::backprop
