// The agent's losses and their gradients through libtorch's autograd: any network (layer and
// batch norm, two actions), and the reference that the hand-derived passes (agent_hand.cpp)
// are tested against.
#include <cmath>

#include "agent/agent.hpp"

namespace trainer {
namespace {

// A batch column [n, width] as a tensor over the batch's own memory.
torch::Tensor column(const std::vector<float>& v, std::int64_t n, std::int64_t width) {
  return torch::from_blob(const_cast<float*>(v.data()), {n, width}, torch::kFloat);
}

}  // namespace

double Agent::critic_gradients_autograd(const pendulum::TransitionBatch& b, std::vector<double>* td_abs) {
  const auto n = static_cast<std::int64_t>(b.size);
  const auto obs = column(b.obs, n, obs_dim_), action = column(b.action, n, action_dim_);
  const auto reward = column(b.reward, n, 1);
  const auto next_obs = column(b.next_obs, n, obs_dim_), terminated = column(b.terminated, n, 1);
  const auto discount = column(b.discount, n, 1), weight = column(b.weight, n, 1);
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    auto next_action = actor_target_->forward(next_obs.narrow(1, 0, actor_dim_));
    if (td3_ && cfg_.target_noise > 0) next_action = (next_action + column(noise_, n, action_dim_)).clamp(-1.0, 1.0);
    auto next_q = critic_value(critic1_target_, next_obs, next_action);
    if (td3_) next_q = torch::min(next_q, critic_value(critic2_target_, next_obs, next_action));
    target = reward + discount * (1.0 - terminated) * next_q;
  }
  const auto td1 = critic_value(critic1_, obs, action) - target;
  auto critic_loss = (weight * td1.square()).mean();
  if (td3_) critic_loss = critic_loss + (weight * (critic_value(critic2_, obs, action) - target).square()).mean();
  for (auto& p : critic_params_) p.mutable_grad().reset();
  critic_loss.backward();
  {
    torch::NoGradGuard no_grad;
    for (std::size_t i = 0; i < critic_params_.size(); ++i) critic_grads_[i].copy_(critic_params_[i].grad());
  }
  if (td_abs) {
    const auto td = td1.detach().abs().to(torch::kDouble).contiguous();
    td_abs->assign(td.data_ptr<double>(), td.data_ptr<double>() + n);
  }
  return critic_loss.item<double>();
}

double Agent::actor_gradients_autograd(const pendulum::TransitionBatch& b) {
  const auto n = static_cast<std::int64_t>(b.size);
  const auto obs = column(b.obs, n, obs_dim_), next_obs = column(b.next_obs, n, obs_dim_);
  for (auto& p : critic_params_) p.requires_grad_(false);  // gradients flow to the action only
  // One actor pass over [s_t; s_{t+n}; s_t + e]: CAPS (Mysore et al. 2021) smooths the policy
  // in time and in state, which keeps its gains finite. The temporal term compares pi(s_t)
  // with pi(s_{t+n}), the batch's next_obs: with n-step returns that is n steps ahead (fewer
  // where the episode ended), not Mysore et al.'s one step.
  const auto seen = obs.narrow(1, 0, actor_dim_);  // the actor's part of the row
  std::vector<torch::Tensor> inputs{seen};
  if (cfg_.smooth_temporal > 0) inputs.push_back(next_obs.narrow(1, 0, actor_dim_));
  if (cfg_.smooth_spatial > 0) inputs.push_back(seen + column(perturb_, n, actor_dim_) / actor_->input_scale);
  const auto actions = actor_->forward(inputs.size() == 1 ? seen : torch::cat(inputs, 0));
  const auto policy_action = actions.slice(0, 0, n);
  auto actor_loss = -critic_value(critic1_, obs, policy_action).mean();
  std::int64_t block = 1;
  if (cfg_.smooth_temporal > 0) {
    const auto next_action = actions.slice(0, block * n, (block + 1) * n);
    actor_loss = actor_loss + cfg_.smooth_temporal * (policy_action - next_action).square().mean();
    ++block;
  }
  if (cfg_.smooth_spatial > 0) {
    const auto nearby_action = actions.slice(0, block * n, (block + 1) * n);
    actor_loss = actor_loss + cfg_.smooth_spatial * (policy_action - nearby_action).square().mean();
  }
  auto params = actor_->parameters();
  for (auto& p : params) p.mutable_grad().reset();
  actor_loss.backward();
  for (auto& p : critic_params_) p.requires_grad_(true);
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < params.size(); ++i) {
    if (params[i].grad().defined()) {
      actor_grads_[i].copy_(params[i].grad());
    } else {
      actor_grads_[i].zero_();
    }
  }
  return actor_loss.item<double>();
}

}  // namespace trainer
