// Hand-derived forward and backward passes of a norm-free MlpNet, on libtorch ops without
// autograd. For 64x64 networks libtorch's per-op cost, not the arithmetic, bounds an update:
// autograd records and replays about three ops per forward op, this runs one op per matrix
// product or activation. Tested against autograd (tests/cpp/test_backprop.cpp).
//
// Layer j: x_{j+1} = act_j(x_j W_j^T + b_j), x_0 = the scaled input. Backward from
// g = dL/dx_{j+1}: g <- g * act_j'(x_{j+1}) (written in terms of the output), then
// dL/dW_j = g^T x_j, dL/db_j = sum_rows g, dL/dx_j = g W_j.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "agent.hpp"

namespace trainer::backprop {

// Whether these passes compute `net` (they do not cover layer or batch norm).
bool supported(const MlpNetImpl& net);

// The layer outputs of one forward pass of the body (no odd symmetrisation):
// x[0] = scaled input [rows, in], x[j + 1] = output of layer j [rows, width_j].
struct Trace {
  std::vector<torch::Tensor> x;
  const torch::Tensor& output() const { return x.back(); }
};

// `scaled_input` [rows, in] is the network input already multiplied by input_scale.
Trace forward(const MlpNetImpl& net, torch::Tensor scaled_input);

// Backpropagates grad_output = dL/d(output) [rows, out] through the trace. When
// param_grads is given, writes dL/dW_j, dL/db_j to param_grads[2j], [2j + 1] (the order of
// net.parameters()). Returns dL/d(raw input) [rows, in] when input_grad, else undefined.
torch::Tensor backward(const MlpNetImpl& net, const Trace& trace, torch::Tensor grad_output,
                       torch::Tensor* param_grads, bool input_grad);

}  // namespace trainer::backprop
