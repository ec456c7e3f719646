#include "agent/fused_adam.hpp"

#include <utility>

namespace trainer {

FusedAdam::FusedAdam(std::vector<torch::Tensor> params, double lr, double weight_decay)
    : params_(std::move(params)), lr_(lr), weight_decay_(weight_decay) {
  for (const auto& p : params_) {
    exp_avgs_.push_back(torch::zeros_like(p));
    exp_avg_sqs_.push_back(torch::zeros_like(p));
    steps_.push_back(torch::zeros({}, torch::kFloat));
  }
}

void FusedAdam::step(const std::vector<torch::Tensor>& grads) {
  TORCH_CHECK(grads.size() == params_.size(), "one gradient per parameter");
  torch::NoGradGuard no_grad;
  // The step counts in place: _foreach_add_ on scalar tensors takes a slow per-tensor path
  // that cost more than the whole Adam step. The same float + 1.
  for (auto& t : steps_) *t.data_ptr<float>() += 1.0f;
  at::_fused_adam_(params_, grads, exp_avgs_, exp_avg_sqs_, {}, steps_, lr_ * lr_factor_, 0.9, 0.999, weight_decay_, 1e-8,
                   /*amsgrad=*/false, /*maximize=*/false);
}

}  // namespace trainer
