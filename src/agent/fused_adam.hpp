// Adam (Kingma & Ba 2015) with L2 weight decay, one fused multi-tensor kernel per step.
// This header includes torch: keep it out of files that do not need it.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

namespace trainer {

// As torch.optim.Adam(fused=True), through at::_fused_adam_: the per-parameter op chain of
// torch::optim::Adam costs more than the arithmetic for networks this small.
class FusedAdam {
 public:
  FusedAdam(std::vector<torch::Tensor> params, double lr, double weight_decay);
  void step(const std::vector<torch::Tensor>& grads);  // one gradient per parameter, in order
  void set_lr_factor(double f) { lr_factor_ = f; }  // multiplies the base learning rate

  // The moments and step counts, for checkpoints (checkpoint.hpp).
  template <class Visitor>
  void visit(Visitor& v, const std::string& prefix) {
    for (std::size_t i = 0; i < params_.size(); ++i) {
      const std::string n = std::to_string(i);
      v(prefix + "_exp_avg" + n, exp_avgs_[i]);
      v(prefix + "_exp_avg_sq" + n, exp_avg_sqs_[i]);
      v(prefix + "_step" + n, steps_[i]);
    }
  }

 private:
  std::vector<torch::Tensor> params_, exp_avgs_, exp_avg_sqs_, steps_;
  double lr_, weight_decay_;
  double lr_factor_ = 1.0;
};

}  // namespace trainer
