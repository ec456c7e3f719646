#include "fused_adam.hpp"

#include <string>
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
  torch::_foreach_add_(steps_, 1);
  at::_fused_adam_(params_, grads, exp_avgs_, exp_avg_sqs_, {}, steps_, lr_ * lr_factor_, 0.9, 0.999, weight_decay_, 1e-8,
                   /*amsgrad=*/false, /*maximize=*/false);
}

void FusedAdam::save(torch::serialize::OutputArchive& archive) const {
  for (std::size_t i = 0; i < params_.size(); ++i) {
    archive.write("exp_avg" + std::to_string(i), exp_avgs_[i]);
    archive.write("exp_avg_sq" + std::to_string(i), exp_avg_sqs_[i]);
    archive.write("step" + std::to_string(i), steps_[i]);
  }
}

void FusedAdam::load(torch::serialize::InputArchive& archive) {
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < params_.size(); ++i) {
    for (auto [name, target] : {std::pair{"exp_avg", &exp_avgs_[i]}, std::pair{"exp_avg_sq", &exp_avg_sqs_[i]},
                                std::pair{"step", &steps_[i]}}) {
      torch::Tensor t;
      archive.read(name + std::to_string(i), t);
      target->copy_(t);
    }
  }
}

}  // namespace trainer
