#include "backprop.hpp"

#include "mlp_net.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>

namespace trainer::backprop {
namespace {

using pendulum::Activation;

// The Fortran BLAS entry point (column-major, 32-bit integers), as libtorch itself calls it.
using SgemmFn = void (*)(const char*, const char*, const int*, const int*, const int*, const float*, const float*,
                         const int*, const float*, const int*, const float*, float*, const int*);

SgemmFn find_sgemm() { return reinterpret_cast<SgemmFn>(dlsym(RTLD_DEFAULT, "sgemm_")); }

const SgemmFn sgemm = find_sgemm();
bool direct_blas_disabled = false;

Activation layer_activation(const MlpNetImpl& net, std::size_t j) {
  if (j + 1 < net.linears.size()) return net.activation;
  return net.tanh_output ? Activation::tanh : Activation::identity;
}

// y = act(z + b) in place over [rows, width], in one pass; the activation is a template
// parameter, so each inner loop is branch-free and vectorises.
template <class Act>
void bias_activation(float* z, const float* b, std::int64_t rows, std::int64_t width, Act act) {
  for (std::int64_t i = 0; i < rows; ++i) {
    float* row = z + i * width;
    for (std::int64_t k = 0; k < width; ++k) row[k] = act(row[k] + b[k]);
  }
}

void bias_activation(Activation a, float* z, const float* b, std::int64_t rows, std::int64_t width) {
  switch (a) {
    case Activation::relu: return bias_activation(z, b, rows, width, [](float v) { return v > 0.0f ? v : 0.0f; });
    case Activation::tanh: return bias_activation(z, b, rows, width, [](float v) { return std::tanh(v); });
    case Activation::elu:
      return bias_activation(z, b, rows, width, [](float v) { return v > 0.0f ? v : std::expm1(v); });
    case Activation::leaky_relu:
      return bias_activation(z, b, rows, width, [](float v) { return v > 0.0f ? v : 0.01f * v; });
    default: return bias_activation(z, b, rows, width, [](float v) { return v; });
  }
}

// g *= act'(pre-activation), from the output y: each activation is monotone, so y alone
// determines its derivative.
void activation_backward(Activation a, float* g, const float* y, std::int64_t count) {
  switch (a) {
    case Activation::relu:
      for (std::int64_t i = 0; i < count; ++i) g[i] = y[i] > 0.0f ? g[i] : 0.0f;
      break;
    case Activation::tanh:
      for (std::int64_t i = 0; i < count; ++i) g[i] *= 1.0f - y[i] * y[i];
      break;
    case Activation::elu:
      for (std::int64_t i = 0; i < count; ++i) g[i] = y[i] > 0.0f ? g[i] : g[i] * (y[i] + 1.0f);
      break;
    case Activation::leaky_relu:
      for (std::int64_t i = 0; i < count; ++i) g[i] = y[i] > 0.0f ? g[i] : 0.01f * g[i];
      break;
    default: break;
  }
}

}  // namespace

bool supported(const MlpNetImpl& net) { return net.layer_norms.empty() && net.batch_norms.empty(); }

bool uses_blas_directly() { return sgemm != nullptr && !direct_blas_disabled; }

void disable_direct_blas(bool disable) { direct_blas_disabled = disable; }

void matmul(bool ta, bool tb, std::int64_t m, std::int64_t n, std::int64_t k, const float* a, std::int64_t lda,
            const float* b, std::int64_t ldb, float* c, std::int64_t ldc) {
  if (uses_blas_directly()) {
    // Row-major C = op(A) op(B) is column-major C^T = op(B)^T op(A)^T: swap the operands.
    const char opa = ta ? 'T' : 'N', opb = tb ? 'T' : 'N';
    const int M = static_cast<int>(n), N = static_cast<int>(m), K = static_cast<int>(k);
    const int LDA = static_cast<int>(ldb), LDB = static_cast<int>(lda), LDC = static_cast<int>(ldc);
    const float one = 1.0f, zero = 0.0f;
    sgemm(&opb, &opa, &M, &N, &K, &one, b, &LDA, a, &LDB, &zero, c, &LDC);
    return;
  }
  auto view = [](const float* p, std::int64_t rows, std::int64_t cols, std::int64_t ld, bool t) {
    auto x = torch::from_blob(const_cast<float*>(p), {rows, cols}, {ld, 1}, torch::kFloat);
    return t ? x.t() : x;
  };
  auto out = torch::from_blob(c, {m, n}, {ldc, 1}, torch::kFloat);
  at::mm_out(out, view(a, ta ? k : m, ta ? m : k, lda, ta), view(b, tb ? n : k, tb ? k : n, ldb, tb));
}

float* Trace::input(std::int64_t rows, std::int64_t width) {
  rows_ = rows;
  if (x_.empty()) x_.resize(1);
  x_[0].resize(static_cast<std::size_t>(rows * width));
  return x_[0].data();
}

const float* Trace::forward(const MlpNetImpl& net) {
  const std::size_t layers = net.linears.size();
  x_.resize(layers + 1);
  for (std::size_t j = 0; j < layers; ++j) {
    const auto& W = net.linears[j]->weight;  // [out, in], contiguous
    const std::int64_t out = W.size(0), in = W.size(1);
    x_[j + 1].resize(static_cast<std::size_t>(rows_ * out));
    matmul(false, true, rows_, out, in, x_[j].data(), in, W.data_ptr<float>(), in, x_[j + 1].data(), out);
    bias_activation(layer_activation(net, j), x_[j + 1].data(), net.linears[j]->bias.data_ptr<float>(), rows_, out);
  }
  return x_.back().data();
}

void Trace::backward(const MlpNetImpl& net, float* g, torch::Tensor* param_grads, float* input_grad) {
  std::int64_t width = 0;
  for (const auto& L : net.linears) width = std::max(width, L->weight.size(1));
  grad_a_.resize(static_cast<std::size_t>(rows_ * width));
  grad_b_.resize(grad_a_.size());
  float* next = grad_a_.data();
  for (std::size_t j = net.linears.size(); j-- > 0;) {
    const auto& W = net.linears[j]->weight;
    const std::int64_t out = W.size(0), in = W.size(1);
    activation_backward(layer_activation(net, j), g, x_[j + 1].data(), rows_ * out);
    if (param_grads) {
      matmul(true, false, out, in, rows_, g, out, x_[j].data(), in, param_grads[2 * j].data_ptr<float>(), in);
      float* db = param_grads[2 * j + 1].data_ptr<float>();
      std::fill(db, db + out, 0.0f);
      for (std::int64_t i = 0; i < rows_; ++i) {
        for (std::int64_t o = 0; o < out; ++o) db[o] += g[i * out + o];
      }
    }
    if (j == 0 && !input_grad) break;
    float* dx = j == 0 ? input_grad : next;
    matmul(false, false, rows_, in, out, g, out, W.data_ptr<float>(), in, dx, in);
    g = dx;
    next = (next == grad_a_.data()) ? grad_b_.data() : grad_a_.data();
  }
  if (input_grad) {
    const float* scale = net.input_scale.data_ptr<float>();
    const std::int64_t in = net.linears[0]->weight.size(1);
    for (std::int64_t i = 0; i < rows_ * in; ++i) input_grad[i] *= scale[i % in];
  }
}

}  // namespace trainer::backprop
