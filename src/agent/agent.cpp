#include "agent/agent.hpp"

#include <algorithm>
#include <cmath>

namespace trainer {
namespace {

void copy_into(const std::vector<torch::Tensor>& from, std::vector<torch::Tensor>& to) {
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < from.size(); ++i) to[i].copy_(from[i]);
}

// Parameters and buffers (batch-norm statistics, input scale) in a fixed order.
std::vector<torch::Tensor> state_tensors(const MlpNet& net) {
  auto out = net->parameters();
  for (const auto& b : net->buffers()) out.push_back(b);
  return out;
}

// The input scale of an observation entry that holds quantity q.
double obs_scale(const AgentConfig& a, pendulum::ObservationEntry::Quantity q) {
  switch (q) {
    case pendulum::ObservationEntry::lean: return a.obs_scale_theta;
    case pendulum::ObservationEntry::angular_velocity: return a.obs_scale_omega;
    case pendulum::ObservationEntry::torque: return a.obs_scale_tau;
    case pendulum::ObservationEntry::action: return a.obs_scale_action;
  }
  return 1.0;
}

// Scales gradients to a total L2 norm of at most max_norm, as torch.nn.utils.clip_grad_norm_.
void clip_grad_norm(std::vector<torch::Tensor>& grads, double max_norm) {
  const double total = at::stack(at::_foreach_norm(grads, 2)).norm().item<double>();
  const double coef = max_norm / (total + 1e-6);
  if (coef < 1.0) at::_foreach_mul_(grads, coef);
}

}  // namespace

Agent::Agent(const Config& config, int obs_dim)
    : cfg_(config.agent),
      obs_dim_(obs_dim + (config.agent.critic_state ? kPrivilegedDim * config.env.action_dim() : 0)),
      actor_dim_(obs_dim),
      action_dim_(config.env.action_dim()),
      td3_(cfg_.algorithm == "td3") {
  // One input scale per observation entry (pendulum::for_each_observation_entry), by what it
  // holds; both axes take the same scales.
  std::vector<float> scale;
  pendulum::for_each_observation_entry(config.env, [&](const pendulum::ObservationEntry& e) {
    scale.push_back(static_cast<float>(obs_scale(cfg_, e.quantity)));
  });
  const int mirror_dim = static_cast<int>(scale.size());  // the context (already in [-1, 1]) is not mirrored
  scale.resize(scale.size() + config.context.fields.size(), 1.0f);
  if (static_cast<int>(scale.size()) != obs_dim) {
    throw std::invalid_argument("agent: the environment's observation has " + std::to_string(obs_dim) +
                                " entries, but env.observe_torque, env.observe_efference, env.sensory_delay and "
                                "context.fields imply " + std::to_string(scale.size()));
  }
  std::vector<float> critic_scale_values = scale;
  if (cfg_.critic_state) {  // privileged_state's entries, per axis
    for (int axis = 0; axis < action_dim_; ++axis) {
      for_each_privileged_entry([&](auto, auto scale) {
        critic_scale_values.push_back(static_cast<float>(scale ? cfg_.*scale : 1.0));
      });
    }
  }
  critic_scale_values.resize(critic_scale_values.size() + action_dim_, 1.0f);  // the actions
  const auto obs_scale = torch::tensor(scale);
  const auto critic_scale = torch::tensor(critic_scale_values);
  auto make_actor = [&] {
    return MlpNet(actor_dim_, cfg_.actor_hidden, action_dim_, cfg_.activation, cfg_.normalization, true, obs_scale,
                  cfg_.odd_actor, mirror_dim, action_dim_);
  };
  auto make_critic = [&] {
    return MlpNet(obs_dim_ + action_dim_, cfg_.critic_hidden, 1, cfg_.activation, cfg_.normalization, false, critic_scale);
  };
  actor_ = make_actor();
  actor_target_ = make_actor();
  critic1_ = make_critic();
  critic1_target_ = make_critic();
  std::vector<MlpNet> online{actor_, critic1_}, target{actor_target_, critic1_target_};
  critic_params_ = critic1_->parameters();
  if (td3_) {
    critic2_ = make_critic();
    critic2_target_ = make_critic();
    online.push_back(critic2_);
    target.push_back(critic2_target_);
    for (const auto& p : critic2_->parameters()) critic_params_.push_back(p);
  }
  for (std::size_t i = 0; i < online.size(); ++i) {
    const auto from = state_tensors(online[i]), to = state_tensors(target[i]);
    for (std::size_t k = 0; k < from.size(); ++k) {
      const bool floating = from[k].is_floating_point();
      (floating ? online_params_ : online_counters_).push_back(from[k]);
      (floating ? target_params_ : target_counters_).push_back(to[k]);
    }
  }
  copy_into(online_params_, target_params_);
  copy_into(online_counters_, target_counters_);
  for (auto& net : target) net->eval();
  actor_scale_ = scale;
  critic_scale_ = critic_scale_values;
  backprop_ = hand_derived_applies() ? Backprop::hand_derived : Backprop::autograd;
  // One action: sgemm's floats throughout, as every one-axis result so far. Two actions: the
  // faster hand loops for the narrow products (the odd actor's four sign patterns make its
  // first layer's weight gradient the update's costliest product).
  for (auto* trace : {&target_actor_trace_, &target_critic_trace_[0], &target_critic_trace_[1], &critic_trace_[0],
                      &critic_trace_[1], &actor_trace_, &actor_critic_trace_}) {
    trace->set_exact(action_dim_ == 1);
  }
  for (const auto& p : critic_params_) critic_grads_.push_back(torch::zeros_like(p).detach());
  for (const auto& p : actor_->parameters()) actor_grads_.push_back(torch::zeros_like(p).detach());
  actor_opt_ = std::make_unique<FusedAdam>(actor_->parameters(), cfg_.actor_lr, cfg_.actor_weight_decay);
  critic_opt_ = std::make_unique<FusedAdam>(critic_params_, cfg_.critic_lr, cfg_.critic_weight_decay);
}

void Agent::start_linear(const std::vector<double>& gain, int model_obs_dim) {
  if (gain.size() != static_cast<std::size_t>(action_dim_) * model_obs_dim) {
    throw std::invalid_argument("train.init_gain has " + std::to_string(gain.size()) + " entries; this model needs " +
                                std::to_string(action_dim_) + " x " + std::to_string(model_obs_dim) +
                                " (actions x observation entries, row-major)");
  }
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(action_dim_, actor_dim_);
  for (int a = 0; a < action_dim_; ++a) {
    for (int i = 0; i < model_obs_dim; ++i) k(a, i) = gain[static_cast<std::size_t>(a) * model_obs_dim + i];
  }
  actor_->embed_linear(k);
  copy_into(online_params_, target_params_);
}

torch::Tensor Agent::critic_value(MlpNet& critic, const torch::Tensor& obs, const torch::Tensor& action) {
  return critic->forward(torch::cat({obs, action}, 1));
}

void Agent::draw_target_noise(std::size_t n, pendulum::Rng& rng) {
  if (!td3_ || cfg_.target_noise <= 0) return;
  noise_.resize(n * static_cast<std::size_t>(action_dim_));
  const double clip = cfg_.target_noise_clip;
  for (auto& x : noise_) x = static_cast<float>(std::clamp(cfg_.target_noise * rng.normal(), -clip, clip));
}

void Agent::draw_perturbations(std::size_t n, pendulum::Rng& rng) {
  perturb_.resize(cfg_.smooth_spatial > 0 ? n * actor_dim_ : 0);
  for (auto& x : perturb_) x = static_cast<float>(cfg_.smooth_sigma * rng.normal());
}

// The hand-derived passes cover one action and two (the ML axis), without layer or batch norm.
bool Agent::hand_derived_applies() const {
  return action_dim_ <= 2 && backprop::supported(*actor_) && backprop::supported(*critic1_);
}

void Agent::set_backprop(Backprop how) {
  if (how == Backprop::hand_derived && !hand_derived_applies()) {
    throw std::invalid_argument("hand-derived gradients do not cover layer or batch norm");
  }
  backprop_ = how;
}

double Agent::critic_gradients(const pendulum::TransitionBatch& b, pendulum::Rng& rng, Backprop how,
                               std::vector<double>* td_abs) {
  draw_target_noise(b.size, rng);
  return how == Backprop::hand_derived ? critic_gradients_hand(b, td_abs) : critic_gradients_autograd(b, td_abs);
}

double Agent::actor_gradients(const pendulum::TransitionBatch& b, pendulum::Rng& rng, Backprop how) {
  draw_perturbations(b.size, rng);
  return how == Backprop::hand_derived ? actor_gradients_hand(b) : actor_gradients_autograd(b);
}

UpdateStats Agent::update(const pendulum::TransitionBatch& b, pendulum::Rng& rng, std::vector<double>* td_abs,
                          bool update_actor) {
  UpdateStats stats;
  stats.critic_loss = critic_gradients(b, rng, backprop_, td_abs);
  if (cfg_.grad_clip > 0) clip_grad_norm(critic_grads_, cfg_.grad_clip);
  if (!std::isfinite(stats.critic_loss)) {
    throw NonFiniteError("non-finite critic loss (" + std::to_string(stats.critic_loss) + ") at update " +
                         std::to_string(updates_ + 1));
  }
  critic_opt_->step(critic_grads_);

  ++updates_;
  if (!update_actor) {
    soft_update();
  } else if (updates_ % (td3_ ? cfg_.policy_delay : 1) == 0) {
    stats.actor_loss = actor_gradients(b, rng, backprop_);
    if (cfg_.grad_clip > 0) clip_grad_norm(actor_grads_, cfg_.grad_clip);
    if (!std::isfinite(stats.actor_loss)) {
      throw NonFiniteError("non-finite actor loss (" + std::to_string(stats.actor_loss) + ") at update " +
                           std::to_string(updates_));
    }
    actor_opt_->step(actor_grads_);
    stats.actor_updated = true;
    soft_update();
  }
  return stats;
}

void Agent::soft_update() {
  torch::NoGradGuard no_grad;
  // lerp: target + tau * (online - target), one fused call over every floating tensor.
  torch::_foreach_lerp_(target_params_, online_params_, cfg_.tau);
  copy_into(online_counters_, target_counters_);
}

}  // namespace trainer
