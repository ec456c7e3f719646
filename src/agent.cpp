#include "agent.hpp"

#include <cmath>

namespace trainer {
namespace {

torch::Tensor activate(pendulum::Activation a, const torch::Tensor& x) {
  switch (a) {
    case pendulum::Activation::relu: return torch::relu(x);
    case pendulum::Activation::tanh: return torch::tanh(x);
    case pendulum::Activation::elu: return torch::elu(x);
    case pendulum::Activation::leaky_relu: return torch::leaky_relu(x, 0.01);
    default: return x;
  }
}

// Parameters are contiguous float32 on the CPU: read them in place, without torch ops
// (the actor is exported after every actor update, for acting).
Eigen::MatrixXd to_matrix(const torch::Tensor& t) {
  TORCH_CHECK(t.is_contiguous() && t.scalar_type() == torch::kFloat && t.dim() == 2, "expected a float matrix");
  return Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
             t.data_ptr<float>(), t.size(0), t.size(1))
      .cast<double>();
}

Eigen::VectorXd to_vector(const torch::Tensor& t) {
  TORCH_CHECK(t.is_contiguous() && t.scalar_type() == torch::kFloat, "expected a float vector");
  return Eigen::Map<const Eigen::VectorXf>(t.data_ptr<float>(), t.numel()).cast<double>();
}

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

}  // namespace

FusedAdam::FusedAdam(std::vector<torch::Tensor> params, double lr, double weight_decay)
    : params_(std::move(params)), lr_(lr), weight_decay_(weight_decay) {
  for (const auto& p : params_) {
    exp_avgs_.push_back(torch::zeros_like(p));
    exp_avg_sqs_.push_back(torch::zeros_like(p));
    steps_.push_back(torch::zeros({}, torch::kFloat));
  }
}

void FusedAdam::zero_grad() {
  for (auto& p : params_) p.mutable_grad().reset();  // set to none, as PyTorch does by default
}

void FusedAdam::step() {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> grads;
  grads.reserve(params_.size());
  for (const auto& p : params_) grads.push_back(p.grad().defined() ? p.grad() : torch::zeros_like(p));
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

MlpNetImpl::MlpNetImpl(int in, const std::vector<int>& hidden, int out, const std::string& act,
                       const std::string& normalization, bool tanh_out, torch::Tensor scale, bool odd_)
    : activation(pendulum::activation_from_name(act)), tanh_output(tanh_out), odd(odd_) {
  input_scale = register_buffer("input_scale", scale.to(torch::kFloat).reshape({in}).clone());
  int width = in;
  for (std::size_t j = 0; j < hidden.size(); ++j) {
    linears.push_back(register_module("linear" + std::to_string(j), torch::nn::Linear(width, hidden[j])));
    if (normalization == "layer") {
      layer_norms.push_back(register_module(
          "layer_norm" + std::to_string(j), torch::nn::LayerNorm(torch::nn::LayerNormOptions({hidden[j]}))));
    } else if (normalization == "batch") {
      batch_norms.push_back(
          register_module("batch_norm" + std::to_string(j), torch::nn::BatchNorm1d(hidden[j])));
    }
    width = hidden[j];
  }
  linears.push_back(register_module("linear" + std::to_string(hidden.size()), torch::nn::Linear(width, out)));
  // Small final layer (Lillicrap et al. 2016, section 7): initial outputs near zero.
  torch::NoGradGuard no_grad;
  linears.back()->weight.uniform_(-3e-3, 3e-3);
  linears.back()->bias.uniform_(-3e-3, 3e-3);
}

torch::Tensor MlpNetImpl::forward(torch::Tensor x) {
  x = x * input_scale;
  if (!odd) return body(x);
  // One pass over [x; -x], so batch norm sees both halves as one batch.
  const auto n = x.size(0);
  const auto y = body(torch::cat({x, -x}, 0));
  return 0.5 * (y.slice(0, 0, n) - y.slice(0, n));
}

torch::Tensor MlpNetImpl::body(torch::Tensor x) {
  const std::size_t hidden = linears.size() - 1;
  for (std::size_t j = 0; j < hidden; ++j) {
    x = linears[j]->forward(x);
    if (!layer_norms.empty()) x = layer_norms[j]->forward(x);
    if (!batch_norms.empty()) x = batch_norms[j]->forward(x);
    x = activate(activation, x);
  }
  x = linears.back()->forward(x);
  return tanh_output ? torch::tanh(x) : x;
}

pendulum::Mlp MlpNetImpl::to_core() const {
  std::vector<pendulum::DenseLayer> layers;
  for (std::size_t j = 0; j < linears.size(); ++j) {
    pendulum::DenseLayer L;
    L.weight = to_matrix(linears[j]->weight);
    L.bias = to_vector(linears[j]->bias);
    const bool last = j + 1 == linears.size();
    L.activation = last ? (tanh_output ? pendulum::Activation::tanh : pendulum::Activation::identity) : activation;
    if (!last && !layer_norms.empty()) {
      L.norm_gain = to_vector(layer_norms[j]->weight);
      L.norm_bias = to_vector(layer_norms[j]->bias);
      L.norm_eps = layer_norms[j]->options.eps();
    }
    if (!last && !batch_norms.empty()) {  // eval-mode batch norm is affine: fold it in
      const auto& bn = batch_norms[j];
      const Eigen::VectorXd a = to_vector(bn->weight).array() /
                                (to_vector(bn->running_var).array() + bn->options.eps()).sqrt();
      L.weight = a.asDiagonal() * L.weight;
      L.bias = (a.array() * (L.bias - to_vector(bn->running_mean)).array()).matrix() + to_vector(bn->bias);
    }
    layers.push_back(std::move(L));
  }
  return pendulum::Mlp(std::move(layers), {}, to_vector(input_scale), {}, odd);
}

Agent::Agent(const Config& config, int obs_dim) : cfg_(config.agent), obs_dim_(obs_dim), td3_(cfg_.algorithm == "td3") {
  std::vector<float> scale{static_cast<float>(cfg_.obs_scale_theta), static_cast<float>(cfg_.obs_scale_omega)};
  if (obs_dim == 3) scale.push_back(static_cast<float>(cfg_.obs_scale_tau));
  const auto obs_scale = torch::tensor(scale);
  const auto critic_scale = torch::cat({obs_scale, torch::ones({1})});
  auto make_actor = [&] {
    return MlpNet(obs_dim, cfg_.actor_hidden, 1, cfg_.activation, cfg_.normalization, true, obs_scale,
                  cfg_.odd_actor);
  };
  auto make_critic = [&] {
    return MlpNet(obs_dim + 1, cfg_.critic_hidden, 1, cfg_.activation, cfg_.normalization, false, critic_scale);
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
    for (const auto& t : state_tensors(online[i])) online_params_.push_back(t);
    for (const auto& t : state_tensors(target[i])) target_params_.push_back(t);
  }
  copy_into(online_params_, target_params_);
  for (auto& net : target) net->eval();
  actor_opt_ = std::make_unique<FusedAdam>(actor_->parameters(), cfg_.actor_lr, cfg_.actor_weight_decay);
  critic_opt_ = std::make_unique<FusedAdam>(critic_params_, cfg_.critic_lr, cfg_.critic_weight_decay);
}

torch::Tensor Agent::critic_value(MlpNet& critic, const torch::Tensor& obs, const torch::Tensor& action) {
  return critic->forward(torch::cat({obs, action}, 1));
}

UpdateStats Agent::update(const pendulum::TransitionBatch& b, pendulum::Rng& rng, std::vector<double>* td_abs) {
  const auto n = static_cast<std::int64_t>(b.size);
  auto col = [n](const std::vector<float>& v, std::int64_t width) {
    return torch::from_blob(const_cast<float*>(v.data()), {n, width}, torch::kFloat);
  };
  const auto obs = col(b.obs, obs_dim_), action = col(b.action, 1), reward = col(b.reward, 1);
  const auto next_obs = col(b.next_obs, obs_dim_), terminated = col(b.terminated, 1);
  const auto discount = col(b.discount, 1), weight = col(b.weight, 1);

  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    auto next_action = actor_target_->forward(next_obs);
    if (td3_ && cfg_.target_noise > 0) {
      noise_.resize(b.size);
      const double clip = cfg_.target_noise_clip;
      for (auto& x : noise_) x = static_cast<float>(std::clamp(cfg_.target_noise * rng.normal(), -clip, clip));
      next_action = (next_action + col(noise_, 1)).clamp(-1.0, 1.0);
    }
    auto next_q = critic_value(critic1_target_, next_obs, next_action);
    if (td3_) next_q = torch::min(next_q, critic_value(critic2_target_, next_obs, next_action));
    target = reward + discount * (1.0 - terminated) * next_q;
  }
  const auto td1 = critic_value(critic1_, obs, action) - target;
  auto critic_loss = (weight * td1.square()).mean();
  if (td3_) critic_loss = critic_loss + (weight * (critic_value(critic2_, obs, action) - target).square()).mean();
  critic_opt_->zero_grad();
  critic_loss.backward();
  if (cfg_.grad_clip > 0) torch::nn::utils::clip_grad_norm_(critic_params_, cfg_.grad_clip);
  UpdateStats stats;
  stats.critic_loss = critic_loss.item<double>();
  if (!std::isfinite(stats.critic_loss)) {
    throw NonFiniteError("non-finite critic loss (" + std::to_string(stats.critic_loss) + ") at update " +
                         std::to_string(updates_ + 1));
  }
  critic_opt_->step();
  if (td_abs) {
    const auto td = td1.detach().abs().to(torch::kDouble).contiguous();
    td_abs->assign(td.data_ptr<double>(), td.data_ptr<double>() + n);
  }

  ++updates_;
  if (updates_ % (td3_ ? cfg_.policy_delay : 1) == 0) {
    for (auto& p : critic_params_) p.requires_grad_(false);  // gradients flow to the action only
    // One actor pass over [s; s'; s + e]: CAPS (Mysore et al. 2021) smooths the policy in
    // time and in state, which keeps its gains finite.
    std::vector<torch::Tensor> inputs{obs};
    if (cfg_.smooth_temporal > 0) inputs.push_back(next_obs);
    if (cfg_.smooth_spatial > 0) {
      perturb_.resize(b.size * obs_dim_);
      for (auto& x : perturb_) x = static_cast<float>(cfg_.smooth_sigma * rng.normal());
      inputs.push_back(obs + col(perturb_, obs_dim_) / actor_->input_scale);
    }
    const auto actions = actor_->forward(inputs.size() == 1 ? obs : torch::cat(inputs, 0));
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
    actor_opt_->zero_grad();
    actor_loss.backward();
    for (auto& p : critic_params_) p.requires_grad_(true);
    if (cfg_.grad_clip > 0) torch::nn::utils::clip_grad_norm_(actor_->parameters(), cfg_.grad_clip);
    stats.actor_loss = actor_loss.item<double>();
    if (!std::isfinite(stats.actor_loss)) {
      throw NonFiniteError("non-finite actor loss (" + std::to_string(stats.actor_loss) + ") at update " +
                           std::to_string(updates_));
    }
    actor_opt_->step();
    stats.actor_updated = true;
    soft_update();
  }
  return stats;
}

void Agent::soft_update() {
  torch::NoGradGuard no_grad;
  // lerp: target + tau * (online - target), one fused call over every tensor.
  torch::_foreach_lerp_(target_params_, online_params_, cfg_.tau);
}

void Agent::save(torch::serialize::OutputArchive& archive) const {
  auto write_net = [&](const char* name, const MlpNet& net) {
    torch::serialize::OutputArchive sub;
    net->save(sub);
    archive.write(name, sub);
  };
  write_net("actor", actor_);
  write_net("actor_target", actor_target_);
  write_net("critic1", critic1_);
  write_net("critic1_target", critic1_target_);
  if (td3_) {
    write_net("critic2", critic2_);
    write_net("critic2_target", critic2_target_);
  }
  torch::serialize::OutputArchive aopt, copt;
  actor_opt_->save(aopt);
  critic_opt_->save(copt);
  archive.write("actor_opt", aopt);
  archive.write("critic_opt", copt);
  archive.write("updates", c10::IValue(updates_));
}

void Agent::load(torch::serialize::InputArchive& archive) {
  auto read_net = [&](const char* name, MlpNet& net) {
    torch::serialize::InputArchive sub;
    archive.read(name, sub);
    net->load(sub);
  };
  read_net("actor", actor_);
  read_net("actor_target", actor_target_);
  read_net("critic1", critic1_);
  read_net("critic1_target", critic1_target_);
  if (td3_) {
    read_net("critic2", critic2_);
    read_net("critic2_target", critic2_target_);
  }
  torch::serialize::InputArchive aopt, copt;
  archive.read("actor_opt", aopt);
  archive.read("critic_opt", copt);
  actor_opt_->load(aopt);
  critic_opt_->load(copt);
  c10::IValue u;
  archive.read("updates", u);
  updates_ = u.toInt();
}

}  // namespace trainer
