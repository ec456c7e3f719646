// DDPG and TD3 agents on libtorch (thesis sections 2.7, 3.1-3.4; Lillicrap et al. 2016;
// Fujimoto et al. 2018): actor and critic networks (mlp_net.hpp), target networks with soft
// updates, Adam (fused_adam.hpp).
// This header includes torch: keep it out of files that do not need it.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "agent/backprop.hpp"
#include "config/schema.hpp"
#include "agent/fused_adam.hpp"
#include "agent/mlp_net.hpp"
#include "pendulum/learning/mlp.hpp"
#include "pendulum/learning/replay_buffer.hpp"
#include "pendulum/model/state.hpp"
#include "pendulum/rng.hpp"

namespace trainer {

// What an asymmetric critic (agent.critic_state) sees besides the actor's observation, per axis
// (AP, then ML): the true present state theta (rad), omega (rad/s), tau(t-1) (N m), the twitch's
// stage u(t-1) (N m), z(t-1) (N m) and the sensory noise's present draws eta_theta, eta_omega
// (standard units). With the observation's delay line and efference copy that is the model's
// Markov state, so the critic's value is a function of what it sees. The one list: each entry's
// State member and the agent's input scale for it (null: 1, already standard).
template <class F>
constexpr void for_each_privileged_entry(F&& f) {
  using S = pendulum::State;
  f(&S::theta, &AgentConfig::obs_scale_theta);
  f(&S::omega, &AgentConfig::obs_scale_omega);
  f(&S::tau, &AgentConfig::obs_scale_tau);
  f(&S::activation, &AgentConfig::obs_scale_tau);
  f(&S::disturbance, &AgentConfig::obs_scale_disturbance);
  f(&S::eta_theta, static_cast<double AgentConfig::*>(nullptr));
  f(&S::eta_omega, static_cast<double AgentConfig::*>(nullptr));
}
constexpr int privileged_entries() {
  int n = 0;
  for_each_privileged_entry([&n](auto, auto) { ++n; });
  return n;
}
inline constexpr int kPrivilegedDim = privileged_entries();  // per axis
inline void privileged_state(const pendulum::State& s, float* out) {  // kPrivilegedDim x axes
  for_each_privileged_entry([&](auto member, auto) { *out++ = static_cast<float>(s.*member); });
  if (!s.ml.empty()) {
    for_each_privileged_entry([&](auto member, auto) { *out++ = static_cast<float>(s.ml.front().*member); });
  }
}

struct UpdateStats {
  double critic_loss = 0.0;
  double actor_loss = 0.0;  // of the last actor update
  bool actor_updated = false;
};

// A non-finite loss or action: training stops, keeping the last good checkpoint.
struct NonFiniteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// How gradients are computed: the hand-derived passes (backprop.hpp; every config without
// layer or batch norm), or autograd (any config; the reference the others are tested against).
enum class Backprop { hand_derived, autograd };

class Agent {
 public:
  // obs_dim: the actor's observation (the model's). With agent.critic_state, replay rows
  // append the true state (privileged_state, each axis's), which only the critic sees.
  Agent(const Config& config, int obs_dim);
  int replay_obs_dim() const { return obs_dim_; }  // width of a replay row's obs
  int actor_obs_dim() const { return actor_dim_; }
  int action_dim() const { return action_dim_; }  // 1, or 2 with the ML axis (env.ml_axis)

  // One gradient update from a mini-batch; writes |TD errors| into td_abs when given.
  // update_actor false: the critic (and the targets) only.
  UpdateStats update(const pendulum::TransitionBatch& batch, pendulum::Rng& rng, std::vector<double>* td_abs,
                     bool update_actor = true);
  // Scales both learning rates (the schedule's value at this point of training).
  void set_lr_factor(double f) {
    actor_opt_->set_lr_factor(f);
    critic_opt_->set_lr_factor(f);
  }

  // The actor as a core MLP: acting and evaluation run in Eigen, without torch.
  pendulum::Mlp export_actor() const { return actor_->to_core(); }
  // Starts the actor (and its target) as the static linear policy action = gain * observation
  // near upright (MlpNetImpl::embed_linear): gain row-major [action_dim, model_obs_dim], on the
  // model's observation; the context's inputs get no gain.
  void start_linear(const std::vector<double>& gain, int model_obs_dim);
  MlpNet& actor() { return actor_; }

  // The losses at the current parameters; their gradients land in critic_grads() and
  // actor_grads() (in the order of the networks' parameters()). update() is built from these.
  // critic_gradients draws the TD3 target-smoothing noise, actor_gradients the CAPS
  // perturbations, from rng, in the same order either way.
  double critic_gradients(const pendulum::TransitionBatch& batch, pendulum::Rng& rng, Backprop how,
                          std::vector<double>* td_abs);
  double actor_gradients(const pendulum::TransitionBatch& batch, pendulum::Rng& rng, Backprop how);
  const std::vector<torch::Tensor>& critic_grads() const { return critic_grads_; }
  const std::vector<torch::Tensor>& actor_grads() const { return actor_grads_; }
  Backprop backprop() const { return backprop_; }
  void set_backprop(Backprop how);  // hand_derived throws where it does not apply

  std::int64_t updates() const { return updates_; }

  // The networks, target networks, optimizer state and update count, for checkpoints
  // (checkpoint.hpp).
  template <class Visitor>
  void visit(Visitor& v) {
    v("actor", *actor_);
    v("actor_target", *actor_target_);
    v("critic1", *critic1_);
    v("critic1_target", *critic1_target_);
    if (td3_) {
      v("critic2", *critic2_);
      v("critic2_target", *critic2_target_);
    }
    actor_opt_->visit(v, "actor_opt");
    critic_opt_->visit(v, "critic_opt");
    v("updates", updates_);
  }

 private:
  torch::Tensor critic_value(MlpNet& critic, const torch::Tensor& obs, const torch::Tensor& action);
  bool hand_derived_applies() const;
  void draw_target_noise(std::size_t n, pendulum::Rng& rng);
  void draw_perturbations(std::size_t n, pendulum::Rng& rng);
  double critic_gradients_autograd(const pendulum::TransitionBatch& b, std::vector<double>* td_abs);
  double actor_gradients_autograd(const pendulum::TransitionBatch& b);
  double critic_gradients_hand(const pendulum::TransitionBatch& b, std::vector<double>* td_abs);
  double actor_gradients_hand(const pendulum::TransitionBatch& b);
  const float* actor_action_hand(const MlpNetImpl& actor, backprop::Trace& trace, const float* obs, std::int64_t n,
                                 std::int64_t stride);
  void critic_input(backprop::Trace& trace, const float* obs, const float* action, std::int64_t n) const;
  void soft_update();

  AgentConfig cfg_;
  int obs_dim_;    // replay row width: the actor's observation [+ the privileged state]
  int actor_dim_;  // the actor's observation, its first columns
  int action_dim_;  // actions: AP [, ML]
  bool td3_;
  MlpNet actor_{nullptr}, actor_target_{nullptr};
  MlpNet critic1_{nullptr}, critic1_target_{nullptr}, critic2_{nullptr}, critic2_target_{nullptr};
  std::unique_ptr<FusedAdam> actor_opt_, critic_opt_;
  // The networks' floating parameters and buffers, which the target networks follow by soft
  // updates, and their integer buffers (batch norm's num_batches_tracked), which they copy.
  std::vector<torch::Tensor> online_params_, target_params_, online_counters_, target_counters_;
  std::vector<torch::Tensor> critic_params_;
  std::vector<torch::Tensor> critic_grads_, actor_grads_;
  std::vector<float> actor_scale_, critic_scale_;  // input scales, as the networks' input_scale
  Backprop backprop_ = Backprop::autograd;
  // Workspaces of the hand-derived passes, reused across updates.
  backprop::Trace target_actor_trace_, target_critic_trace_[2], critic_trace_[2], actor_trace_, actor_critic_trace_;
  std::vector<float> next_action_, target_, grad_q_, grad_in_, action_, grad_action_, actor_obs_;
  std::int64_t updates_ = 0;
  std::vector<float> noise_;    // target-policy smoothing draws
  std::vector<float> perturb_;  // CAPS state perturbations
};

}  // namespace trainer
