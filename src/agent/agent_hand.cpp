// The agent's losses and their gradients on raw buffers, derived by hand (backprop.hpp): the
// same losses as agent_autograd.cpp for one action and networks without normalisation.
#include <algorithm>
#include <cmath>

#include "agent/agent.hpp"
#include "agent/backprop.hpp"

namespace trainer {

void Agent::critic_input(backprop::Trace& trace, const float* obs, const float* action, std::int64_t n) const {
  const std::int64_t w = obs_dim_ + 1;
  float* x = trace.input(n, w);
  for (std::int64_t i = 0; i < n; ++i) {
    for (int k = 0; k < obs_dim_; ++k) x[i * w + k] = obs[i * obs_dim_ + k] * critic_scale_[k];
    x[i * w + obs_dim_] = action[i] * critic_scale_[obs_dim_];
  }
}

// pi(obs) [n]; an odd actor runs one pass over [x; -x]. Valid until the trace's next use.
// obs: n rows of `stride` values, the actor's inputs their first actor_dim_.
const float* Agent::actor_action_hand(const MlpNetImpl& actor, backprop::Trace& trace, const float* obs,
                                      std::int64_t n, std::int64_t stride) {
  const std::int64_t d = actor_dim_, k_mirror = actor.mirror_dim;
  // The first layer computes one product for [x; -x] only when every input is mirrored.
  float* x = trace.input(actor.odd ? 2 * n : n, d, actor.odd && k_mirror == d);
  for (std::int64_t i = 0; i < n; ++i) {
    for (std::int64_t k = 0; k < d; ++k) x[i * d + k] = obs[i * stride + k] * actor_scale_[k];
  }
  if (actor.odd && k_mirror == d) {
    for (std::int64_t i = 0; i < n * d; ++i) x[n * d + i] = -x[i];
  } else if (actor.odd) {  // a context policy: the context columns keep their sign
    for (std::int64_t i = 0; i < n; ++i) {
      for (std::int64_t k = 0; k < d; ++k) x[(n + i) * d + k] = k < k_mirror ? -x[i * d + k] : x[i * d + k];
    }
  }
  const float* z = trace.forward(actor);
  if (!actor.odd) return z;
  action_.resize(n);
  for (std::int64_t i = 0; i < n; ++i) action_[i] = 0.5f * (z[i] - z[n + i]);
  return action_.data();
}

double Agent::critic_gradients_hand(const pendulum::TransitionBatch& b, std::vector<double>* td_abs) {
  const auto n = static_cast<std::int64_t>(b.size);
  // y = r + gamma^n (1 - terminated) Q'(s_{t+n}, pi'(s_{t+n}) [+ clipped noise]), s_{t+n} the
  // batch's next_obs; TD3 takes the smaller Q'.
  const float* pi_next = actor_action_hand(*actor_target_, target_actor_trace_, b.next_obs.data(), n, obs_dim_);
  next_action_.assign(pi_next, pi_next + n);
  if (td3_ && cfg_.target_noise > 0) {
    for (std::int64_t i = 0; i < n; ++i) next_action_[i] = std::clamp(next_action_[i] + noise_[i], -1.0f, 1.0f);
  }
  MlpNet* targets[2] = {&critic1_target_, &critic2_target_};
  MlpNet* critics[2] = {&critic1_, &critic2_};
  const int count = td3_ ? 2 : 1;
  target_.resize(n);
  for (int c = 0; c < count; ++c) {
    critic_input(target_critic_trace_[c], b.next_obs.data(), next_action_.data(), n);
    const float* q = target_critic_trace_[c].forward(**targets[c]);
    for (std::int64_t i = 0; i < n; ++i) target_[i] = c == 0 ? q[i] : std::min(target_[i], q[i]);
  }
  for (std::int64_t i = 0; i < n; ++i) target_[i] = b.reward[i] + b.discount[i] * (1.0f - b.terminated[i]) * target_[i];

  // L = mean(w (Q(s, a) - y)^2) per critic; dL/dQ = 2 w (Q - y) / n.
  double loss = 0.0;
  const std::size_t per_critic = critic_grads_.size() / count;
  grad_q_.resize(n);
  for (int c = 0; c < count; ++c) {
    auto& trace = critic_trace_[c];
    critic_input(trace, b.obs.data(), b.action.data(), n);
    const float* q = trace.forward(**critics[c]);
    const bool keep_td = c == 0 && td_abs;
    if (keep_td) td_abs->resize(n);
    double sum = 0.0;
    for (std::int64_t i = 0; i < n; ++i) {
      const float td = q[i] - target_[i];
      sum += static_cast<double>(b.weight[i]) * td * td;
      grad_q_[i] = 2.0f * b.weight[i] * td / static_cast<float>(n);
      if (keep_td) (*td_abs)[i] = std::abs(static_cast<double>(td));
    }
    loss += sum / static_cast<double>(n);
    trace.backward(**critics[c], grad_q_.data(), critic_grads_.data() + c * per_critic, nullptr);
  }
  return loss;
}

double Agent::actor_gradients_hand(const pendulum::TransitionBatch& b) {
  const auto n = static_cast<std::int64_t>(b.size);
  const std::int64_t d = obs_dim_, k = actor_dim_;
  const bool temporal = cfg_.smooth_temporal > 0, spatial = cfg_.smooth_spatial > 0;
  const std::int64_t blocks = 1 + temporal + spatial, m = blocks * n;  // [s_t; s_{t+n}; s_t + e]
  const bool odd = actor_->odd;
  actor_obs_.resize(m * k);
  for (std::int64_t i = 0; i < n; ++i) {
    for (std::int64_t j = 0; j < k; ++j) {
      const std::int64_t r = i * k + j;
      actor_obs_[r] = b.obs[i * d + j];
      if (temporal) actor_obs_[n * k + r] = b.next_obs[i * d + j];
      if (spatial) actor_obs_[(blocks - 1) * n * k + r] = b.obs[i * d + j] + perturb_[r] / actor_scale_[j];
    }
  }
  const float* a = actor_action_hand(*actor_, actor_trace_, actor_obs_.data(), m, k);

  // L = -mean Q(s_t, pi(s_t)) + w_t mean (pi(s_t) - pi(s_{t+n}))^2 + w_s mean (pi(s_t) - pi(s_t + e))^2,
  // s_{t+n} the batch's next_obs (see actor_gradients_autograd).
  critic_input(actor_critic_trace_, b.obs.data(), a, n);
  const float* q = actor_critic_trace_.forward(*critic1_);
  double q_sum = 0.0;
  for (std::int64_t i = 0; i < n; ++i) q_sum += q[i];
  grad_q_.assign(n, -1.0f / static_cast<float>(n));
  grad_in_.resize(n * (d + 1));
  actor_critic_trace_.backward(*critic1_, grad_q_.data(), nullptr, grad_in_.data());

  std::vector<float>& ga = grad_action_;
  ga.resize(odd ? 2 * m : m);
  double temporal_sum = 0.0, spatial_sum = 0.0;
  const float inv_n = 1.0f / static_cast<float>(n);
  for (std::int64_t i = 0; i < n; ++i) {
    ga[i] = grad_in_[i * (d + 1) + d];
    if (temporal) {
      const float diff = a[i] - a[n + i];
      temporal_sum += static_cast<double>(diff) * diff;
      const float g = 2.0f * static_cast<float>(cfg_.smooth_temporal) * diff * inv_n;
      ga[i] += g;
      ga[n + i] = -g;
    }
    if (spatial) {
      const std::int64_t j = (blocks - 1) * n + i;
      const float diff = a[i] - a[j];
      spatial_sum += static_cast<double>(diff) * diff;
      const float g = 2.0f * static_cast<float>(cfg_.smooth_spatial) * diff * inv_n;
      ga[i] += g;
      ga[j] = -g;
    }
  }
  if (odd) {  // a = (z_top - z_bottom) / 2
    for (std::int64_t r = 0; r < m; ++r) {
      ga[r] *= 0.5f;
      ga[m + r] = -ga[r];
    }
  }
  actor_trace_.backward(*actor_, ga.data(), actor_grads_.data(), nullptr);
  const double nd = static_cast<double>(n);
  return -q_sum / nd + cfg_.smooth_temporal * temporal_sum / nd + cfg_.smooth_spatial * spatial_sum / nd;
}

}  // namespace trainer
