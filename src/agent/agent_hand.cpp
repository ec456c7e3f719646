// The agent's losses and their gradients on raw buffers, derived by hand (backprop.hpp): the
// same losses as agent_autograd.cpp for one or two actions and networks without normalisation.
#include <algorithm>
#include <cmath>

#include "agent/agent.hpp"
#include "agent/backprop.hpp"

namespace trainer {

void Agent::critic_input(backprop::Trace& trace, const float* obs, const float* action, std::int64_t n) const {
  const std::int64_t A = action_dim_, w = obs_dim_ + A;
  float* x = trace.input(n, w);
  for (std::int64_t i = 0; i < n; ++i) {
    for (int k = 0; k < obs_dim_; ++k) x[i * w + k] = obs[i * obs_dim_ + k] * critic_scale_[k];
    for (std::int64_t c = 0; c < A; ++c) x[i * w + obs_dim_ + c] = action[i * A + c] * critic_scale_[obs_dim_ + c];
  }
}

// pi(obs) [n, A]; an odd actor runs one pass over [x; -x], or on two axes over the four sign
// patterns of the axes' blocks (MlpNetImpl::forward). Valid until the trace's next use.
// obs: n rows of `stride` values, the actor's inputs their first actor_dim_.
const float* Agent::actor_action_hand(const MlpNetImpl& actor, backprop::Trace& trace, const float* obs,
                                      std::int64_t n, std::int64_t stride) {
  const std::int64_t d = actor_dim_, k_mirror = actor.mirror_dim;
  const std::int64_t patterns = !actor.odd ? 1 : actor.odd_axes == 2 ? 4 : 2;
  // The first layer computes one product for [x; -x] only when every input is mirrored; over
  // the two axes' four sign patterns it computes per block from the base rows.
  const bool mirrored = patterns == 2 && k_mirror == d;
  float* x = patterns == 4 ? trace.input_axis_patterns(n, d, k_mirror / 2) : trace.input(patterns * n, d, mirrored);
  for (std::int64_t i = 0; i < n; ++i) {
    for (std::int64_t k = 0; k < d; ++k) x[i * d + k] = obs[i * stride + k] * actor_scale_[k];
  }
  if (mirrored) {
    for (std::int64_t i = 0; i < n * d; ++i) x[n * d + i] = -x[i];
  } else if (patterns == 2) {  // a context policy: the context columns keep their sign
    for (std::int64_t i = 0; i < n; ++i) {
      for (std::int64_t k = 0; k < d; ++k) x[(n + i) * d + k] = k < k_mirror ? -x[i * d + k] : x[i * d + k];
    }
  }
  const float* z = trace.forward(actor);
  if (patterns == 1) return z;
  const std::int64_t A = action_dim_;
  action_.resize(n * A);
  if (patterns == 2) {
    for (std::int64_t i = 0; i < n * A; ++i) action_[i] = 0.5f * (z[i] - z[n * A + i]);
    return action_.data();
  }
  // a_AP odd in the AP block and even in ML, a_ML the reverse: y0 x, y1 AP flipped, y2 ML, y3 both.
  const float* y0 = z;
  const float* y1 = z + n * A;
  const float* y2 = z + 2 * n * A;
  const float* y3 = z + 3 * n * A;
  for (std::int64_t i = 0; i < n; ++i) {
    action_[i * 2] = 0.25f * (y0[i * 2] - y1[i * 2] + y2[i * 2] - y3[i * 2]);
    action_[i * 2 + 1] = 0.25f * (y0[i * 2 + 1] + y1[i * 2 + 1] - y2[i * 2 + 1] - y3[i * 2 + 1]);
  }
  return action_.data();
}

double Agent::critic_gradients_hand(const pendulum::TransitionBatch& b, std::vector<double>* td_abs) {
  const auto n = static_cast<std::int64_t>(b.size);
  // y = r + gamma^n (1 - terminated) Q'(s_{t+n}, pi'(s_{t+n}) [+ clipped noise]), s_{t+n} the
  // batch's next_obs; TD3 takes the smaller Q'.
  const float* pi_next = actor_action_hand(*actor_target_, target_actor_trace_, b.next_obs.data(), n, obs_dim_);
  const std::int64_t na = n * action_dim_;
  next_action_.assign(pi_next, pi_next + na);
  if (td3_ && cfg_.target_noise > 0) {
    for (std::int64_t i = 0; i < na; ++i) next_action_[i] = std::clamp(next_action_[i] + noise_[i], -1.0f, 1.0f);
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
  // s_{t+n} the batch's next_obs, the means over every action entry (see actor_gradients_autograd).
  const std::int64_t A = action_dim_, na = n * A, w = d + A;
  critic_input(actor_critic_trace_, b.obs.data(), a, n);
  const float* q = actor_critic_trace_.forward(*critic1_);
  double q_sum = 0.0;
  for (std::int64_t i = 0; i < n; ++i) q_sum += q[i];
  grad_q_.assign(n, -1.0f / static_cast<float>(n));
  grad_in_.resize(n * w);
  actor_critic_trace_.backward(*critic1_, grad_q_.data(), nullptr, grad_in_.data());

  // ga: dL/d(action) [m, A]; then dL/d(body output) over the sign patterns.
  const std::int64_t patterns = !odd ? 1 : actor_->odd_axes == 2 ? 4 : 2;
  std::vector<float>& ga = grad_action_;
  ga.resize(patterns * m * A);
  double temporal_sum = 0.0, spatial_sum = 0.0;
  const float inv_na = 1.0f / static_cast<float>(na);
  for (std::int64_t i = 0; i < na; ++i) {
    ga[i] = grad_in_[(i / A) * w + d + i % A];
    if (temporal) {
      const float diff = a[i] - a[na + i];
      temporal_sum += static_cast<double>(diff) * diff;
      const float g = 2.0f * static_cast<float>(cfg_.smooth_temporal) * diff * inv_na;
      ga[i] += g;
      ga[na + i] = -g;
    }
    if (spatial) {
      const std::int64_t j = (blocks - 1) * na + i;
      const float diff = a[i] - a[j];
      spatial_sum += static_cast<double>(diff) * diff;
      const float g = 2.0f * static_cast<float>(cfg_.smooth_spatial) * diff * inv_na;
      ga[i] += g;
      ga[j] = -g;
    }
  }
  const std::int64_t ma = m * A;
  if (patterns == 2) {  // a = (z_top - z_bottom) / 2
    for (std::int64_t r = 0; r < ma; ++r) {
      ga[r] *= 0.5f;
      ga[ma + r] = -ga[r];
    }
  } else if (patterns == 4) {  // a_AP = (y0 - y1 + y2 - y3) / 4, a_ML = (y0 + y1 - y2 - y3) / 4
    for (std::int64_t r = 0; r < m; ++r) {
      const float g_ap = 0.25f * ga[r * 2], g_ml = 0.25f * ga[r * 2 + 1];
      const float sign_ap[4] = {1.0f, -1.0f, 1.0f, -1.0f}, sign_ml[4] = {1.0f, 1.0f, -1.0f, -1.0f};
      for (std::int64_t p = 3; p >= 0; --p) {  // p = 0 last: it overwrites ga's own rows
        ga[(p * m + r) * 2] = sign_ap[p] * g_ap;
        ga[(p * m + r) * 2 + 1] = sign_ml[p] * g_ml;
      }
    }
  }
  actor_trace_.backward(*actor_, ga.data(), actor_grads_.data(), nullptr);
  const double nd = static_cast<double>(n);
  const double nad = static_cast<double>(na);
  return -q_sum / nd + cfg_.smooth_temporal * temporal_sum / nad + cfg_.smooth_spatial * spatial_sum / nad;
}

}  // namespace trainer
