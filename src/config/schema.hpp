// The trainer's configuration, declared once: plain structs with the defaults, and for each
// section one list, for_each_*_field, that gives every field's JSON name, its description
// with the unit, and its valid values. The JSON reader, the writer (--dump-config) and
// validation all walk these lists, as pendulum::for_each_field does for the model (env).
// No torch here.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "pendulum/model/axis.hpp"
#include "pendulum/model/params.hpp"
#include "pendulum/policy.hpp"

namespace trainer {

// Each member's meaning, unit and range is in the field list below.
struct AgentConfig {
  std::string algorithm = "ddpg";
  std::vector<int> actor_hidden = {64, 64};
  std::vector<int> critic_hidden = {64, 64};
  std::string activation = "relu";
  std::string normalization = "none";
  bool odd_actor = true;
  double actor_lr = 1e-4;
  double critic_lr = 1e-3;
  std::string lr_schedule = "linear";
  double actor_weight_decay = 0.0;
  double critic_weight_decay = 0.0;
  double gamma = 0.98;
  double tau = 0.005;
  int batch_size = 256;
  std::int64_t buffer_size = 1000000;
  int n_step = 5;
  bool prioritized = false;
  double per_alpha = 0.6;
  double per_beta0 = 0.4;
  double per_eps = 1e-6;
  double grad_clip = 0.0;
  std::string exploration = "ou";
  double exploration_sigma = 0.2;
  double ou_theta = 0.15;
  double ou_dt = 0.01;
  int policy_delay = 2;
  double target_noise = 0.2;
  double target_noise_clip = 0.5;
  double smooth_temporal = 1.0;
  double smooth_spatial = 0.3;
  double smooth_sigma = 0.05;
  double obs_scale_theta = 10.0;
  double obs_scale_omega = 2.0;
  double obs_scale_tau = 0.01;
  double obs_scale_action = 10.0;
  bool critic_state = false;
  double obs_scale_disturbance = 3.0;
  double reward_scale = 3000.0;
  double termination_penalty = 0.0;
  double alive_bonus = 0.0;
};

struct TrainConfig {
  std::int64_t total_steps = 30000;
  std::int64_t learning_starts = 1000;
  std::string random_phase = "uniform";
  std::int64_t actor_starts = 0;
  int train_freq = 1;
  int gradient_steps = 1;
  std::int64_t eval_every = 2500;
  int eval_episodes = 5;
  double eval_seconds = 60.0;
  std::int64_t eval_seed = 1000000;
  // A cost per step that evaluations are also given as a multiple of (0: none).
  double cost_floor = 0.0;
  // The policy the run delivers: last (actor_last.txt) or best (actor_best.txt, early stopping).
  std::string deliver = "last";
  // The actor's start: random, or best_static (the linearised model's best static linear policy,
  // init_gain, which the Python launch computes).
  std::string init_policy = "random";
  std::vector<double> init_gain;
  // The classical reference controller's gains per axis, m g l units (reference_kp, ..., reference_kp_ml, ...).
  std::array<pendulum::AxisGains, pendulum::kMaxAxes> reference = {pendulum::AxisGains{1.3, 0.3, 0.0},
                                                                   pendulum::AxisGains{1.3, 0.3, 0.0}};
  std::int64_t checkpoint_every = 10000;
  std::int64_t seed = 0;
  int threads = 1;
};

// Domain randomisation with context (pendulum/context.hpp): at every episode reset the
// training environment draws these model fields, and the networks see them normalised to
// [-1, 1] after the observation. Evaluation runs at env's own values. Empty = off.
struct ContextConfig {
  std::vector<std::string> fields;
  std::vector<double> low;
  std::vector<double> high;
  std::vector<bool> log;
};

struct OutputConfig {
  std::string run_dir = "runs/default";
  bool progress = true;
};

struct Config {
  pendulum::Params env;
  AgentConfig agent;
  TrainConfig train;
  OutputConfig output;
  ContextConfig context;
};

// A field's valid values. Numbers (and each entry of an array of numbers): a Range. Strings:
// one of `words`, or any non-empty text when there are none. Arrays: at least min_items
// entries. Flags take both values.
struct Rule {
  pendulum::Range range{-pendulum::range::inf, pendulum::range::inf};  // any finite number
  std::vector<std::string_view> words;
  std::size_t min_items = 0;

  Rule(pendulum::Range r, std::size_t min = 0) : range(r), min_items(min) {}
  Rule(std::initializer_list<std::string_view> w) : words(w) {}
};

namespace rule {
using pendulum::Range;
inline constexpr double inf = pendulum::range::inf;
inline const Rule any{Range{-inf, inf}};
inline const Rule flag{pendulum::range::flag};
inline const Rule text{};                 // any non-empty string
inline const Rule rate{Range{0.0, 1.0, true, false}};  // a step size or fraction in (0, 1]
inline const Rule fraction{Range{0.0, 1.0}};          // [0, 1]
inline const Rule obs_scale{Range{0.0, 1e4, true, false}};  // network input per unit of the signal
inline const Rule steps{Range{0.0, 1e10}};           // env steps: 1e10 is about 3 years at 100 Hz
inline const Rule gain{Range{0.0, 20.0}};            // a classical gain in m g l units: 20 is far past any fit
inline const Rule seed{Range{0.0, 9007199254740992.0}};  // 2^53: exact in a double, as JSON carries it
}  // namespace rule

// Calls f(name, member pointer, description with unit, Rule) for every agent field, in the
// order --dump-config writes them.
template <class F>
void for_each_agent_field(F&& f) {
  using namespace rule;
  f("algorithm", &AgentConfig::algorithm, "ddpg, or td3 (twin critics, target smoothing, delayed actor)",
    Rule{"ddpg", "td3"});
  f("actor_hidden", &AgentConfig::actor_hidden, "hidden layer widths of the actor, units", Rule{Range{1, 65536}, 1});
  f("critic_hidden", &AgentConfig::critic_hidden, "hidden layer widths of the critic, units", Rule{Range{1, 65536}, 1});
  f("activation", &AgentConfig::activation, "hidden activation", Rule{"relu", "tanh", "elu", "leaky_relu"});
  f("normalization", &AgentConfig::normalization, "normalisation of each hidden layer", Rule{"none", "layer", "batch"});
  f("odd_actor", &AgentConfig::odd_actor, "the actor is antisymmetric, pi(-s) = -pi(s): the body's mirror symmetry",
    flag);
  // Adam is unstable well below a step of 1; 1e-4 and 1e-3 are the usual DDPG rates.
  f("actor_lr", &AgentConfig::actor_lr, "Adam learning rate of the actor, 1/update", rate);
  f("critic_lr", &AgentConfig::critic_lr, "Adam learning rate of the critic, 1/update", rate);
  f("lr_schedule", &AgentConfig::lr_schedule, "constant, or linear: both rates fall linearly to 0 at total_steps",
    Rule{"constant", "linear"});
  f("actor_weight_decay", &AgentConfig::actor_weight_decay, "L2 weight decay of the actor, dimensionless", fraction);
  f("critic_weight_decay", &AgentConfig::critic_weight_decay, "L2 weight decay of the critic, dimensionless",
    fraction);
  f("gamma", &AgentConfig::gamma, "discount per step, dimensionless", Rule{Range{0.0, 1.0, false, true}});
  f("tau", &AgentConfig::tau, "soft target update rate, dimensionless", rate);
  f("batch_size", &AgentConfig::batch_size, "mini-batch size, transitions", Rule{Range{1, 65536}});
  // 1e8 transitions of a few floats each is already tens of GB.
  f("buffer_size", &AgentConfig::buffer_size, "replay capacity, transitions", Rule{Range{1, 1e8}});
  f("n_step", &AgentConfig::n_step, "n of n-step returns, steps", Rule{Range{1, 1000}});
  f("prioritized", &AgentConfig::prioritized, "proportional prioritized replay (Schaul et al. 2016)", flag);
  // alpha = 0 is uniform, 1 fully proportional; beyond 1 a few transitions take every draw.
  f("per_alpha", &AgentConfig::per_alpha, "priority exponent alpha, dimensionless", fraction);
  f("per_beta0", &AgentConfig::per_beta0, "initial importance exponent beta (annealed to 1), dimensionless",
    fraction);
  f("per_eps", &AgentConfig::per_eps, "priority offset eps, in TD-error units", rate);
  f("grad_clip", &AgentConfig::grad_clip, "largest gradient L2 norm per network, 0 = off", Rule{Range{0.0, 1e6}});
  f("exploration", &AgentConfig::exploration, "action noise", Rule{"gaussian", "ou"});
  // Actions lie in [-1, 1]: noise of SD 2 already saturates nearly every action.
  f("exploration_sigma", &AgentConfig::exploration_sigma, "action-noise scale, in action units", Rule{Range{0.0, 2.0}});
  f("ou_theta", &AgentConfig::ou_theta, "OU mean reversion, 1/time unit", Rule{Range{0.0, 100.0}});
  f("ou_dt", &AgentConfig::ou_dt, "OU time step, time units", rate);
  f("policy_delay", &AgentConfig::policy_delay, "critic updates per actor update (td3), updates", Rule{Range{1, 100}});
  f("target_noise", &AgentConfig::target_noise, "target-policy smoothing noise SD (td3), action units",
    Rule{Range{0.0, 2.0}});
  f("target_noise_clip", &AgentConfig::target_noise_clip, "clip of the smoothing noise (td3), action units",
    Rule{Range{0.0, 2.0}});
  // CAPS weights (Mysore et al. 2021); the fitted recipe uses 300.
  f("smooth_temporal", &AgentConfig::smooth_temporal,
    "actor loss weight on (pi(s_t) - pi(s_{t+n}))^2, s_{t+n} the batch's next_obs (CAPS), 1/action^2",
    Rule{Range{0.0, 1e6}});
  f("smooth_spatial", &AgentConfig::smooth_spatial, "actor loss weight on (pi(s) - pi(s + e))^2 (CAPS), 1/action^2",
    Rule{Range{0.0, 1e6}});
  f("smooth_sigma", &AgentConfig::smooth_sigma, "SD of e, in network-input units (after the observation scales)",
    Rule{Range{0.0, 10.0}});
  // The scales bring the seen signals to order 1; 1e4 per unit already maps a
  // 0.1 mrad lean to 1.
  f("obs_scale_theta", &AgentConfig::obs_scale_theta, "network input = theta * this, 1/rad", obs_scale);
  f("obs_scale_omega", &AgentConfig::obs_scale_omega, "network input = omega * this, s/rad", obs_scale);
  f("obs_scale_tau", &AgentConfig::obs_scale_tau, "network input = tau(t-1) * this (env.observe_torque), 1/(N m)",
    obs_scale);
  f("obs_scale_action", &AgentConfig::obs_scale_action,
    "network input = a(t-k) * this (env.observe_efference), dimensionless", obs_scale);
  f("critic_state", &AgentConfig::critic_state,
    "the critic also sees each axis's true present state theta, omega, tau(t-1), the twitch's u(t-1), z(t-1) and "
    "the sensory noise's draws (asymmetric actor-critic, Pinto et al. 2018)", flag);
  f("obs_scale_disturbance", &AgentConfig::obs_scale_disturbance, "critic input = z(t-1) * this (critic_state), "
    "1/(N m)", obs_scale);
  f("reward_scale", &AgentConfig::reward_scale, "training reward = this * shaped reward, dimensionless",
    Rule{Range{0.0, 1e6, true, false}});
  f("termination_penalty", &AgentConfig::termination_penalty,
    "subtracted from the reward of a falling step, reward units", Rule{Range{0.0, 1e6}});
  f("alive_bonus", &AgentConfig::alive_bonus, "added to the reward of every step, reward units",
    Rule{Range{-1e6, 1e6}});
}

// The reference controller's gains, declared once for every axis: their names on each axis
// follow axis.hpp's rule (reference_kp, reference_kp_ml).
struct ReferenceGainField {
  const char* name;
  double pendulum::AxisGains::*member;
  const char* doc;
};
inline constexpr ReferenceGainField kReferenceGains[] = {
    {"reference_kp", &pendulum::AxisGains::kp, "classical reference controller's proportional gain, m g l / rad"},
    {"reference_kd", &pendulum::AxisGains::kd, "classical reference controller's derivative gain, m g l s / rad"},
    {"reference_ki", &pendulum::AxisGains::ki, "classical reference controller's integral gain, m g l / (rad s)"},
};
// One axis's reference gain in a TrainConfig (pendulum::field reaches it).
struct ReferenceGain {
  int axis;
  double pendulum::AxisGains::*member;
  double& operator()(TrainConfig& t) const { return t.reference[static_cast<std::size_t>(axis)].*member; }
  const double& operator()(const TrainConfig& t) const {
    return t.reference[static_cast<std::size_t>(axis)].*member;
  }
};
inline constexpr auto kReferenceGainTexts =
    pendulum::spell_per_axis(kReferenceGains, pendulum::NameRule::suffix, pendulum::DocRule::label);

template <class F>
void for_each_train_field(F&& f) {
  using namespace rule;
  f("total_steps", &TrainConfig::total_steps, "environment steps, steps", Rule{Range{1, 1e10}});
  f("learning_starts", &TrainConfig::learning_starts, "steps of the random phase before learning, steps", steps);
  // uniform: actions uniform in [-1, 1]. policy_noise: the initial actor's actions (near 0) plus
  // the exploration noise, for objectives whose cost on the command's change (env.w_rate)
  // uniform actions would swamp.
  f("random_phase", &TrainConfig::random_phase, "the random phase's actions", Rule{"uniform", "policy_noise"});
  f("actor_starts", &TrainConfig::actor_starts,
    "env steps before the actor's first update (until then only the critic learns, the initial actor's values), "
    "steps",
    steps);
  f("train_freq", &TrainConfig::train_freq, "env steps between update rounds, steps", Rule{Range{1, 1e6}});
  f("gradient_steps", &TrainConfig::gradient_steps, "updates per round, updates", Rule{Range{0, 1000}});
  f("eval_every", &TrainConfig::eval_every, "env steps between evaluations, steps", Rule{Range{1, 1e10}});
  f("eval_episodes", &TrainConfig::eval_episodes, "episodes per evaluation, episodes", Rule{Range{1, 10000}});
  // The first 5 s are a transient that the COP measures skip.
  f("eval_seconds", &TrainConfig::eval_seconds, "length of an evaluation episode, s",
    Rule{Range{5.0, 3600.0, true, false}});
  f("eval_seed", &TrainConfig::eval_seed, "evaluation episode i uses seed eval_seed + i", seed);
  f("cost_floor", &TrainConfig::cost_floor,
    "cost per step that evaluations are also given as a multiple of, 0 for none (python -m pendulum_core train "
    "fills in the linearised model's best static linear policy over eval_seconds), 1",
    Rule{Range{0.0, 1e6}});
  // best: the policy of the evaluation that survived most, then cost least; evaluations use their
  // own seeds (eval_seed), so the choice is not made on the runs that measure it afterwards.
  f("deliver", &TrainConfig::deliver,
    "the policy the run delivers, which every command that reads the run takes: last (actor_last.txt, the "
    "last evaluated) or best (actor_best.txt, the best evaluation: most survival, then least cost)",
    Rule{"last", "best"});
  f("init_policy", &TrainConfig::init_policy,
    "the actor's start: random, or best_static, the linearised model's best static linear policy of the "
    "observation over eval_seconds (init_gain, which python -m pendulum_core train fills in)",
    Rule{"random", "best_static"});
  f("init_gain", &TrainConfig::init_gain,
    "with init_policy best_static, that policy's gain: action per observation entry, row-major [actions, "
    "observation entries]; empty otherwise",
    any);
  for (int axis = 0; axis < pendulum::kMaxAxes; ++axis) {
    for (std::size_t i = 0; i < std::size(kReferenceGains); ++i) {
      const pendulum::SpelledText& text = kReferenceGainTexts[i][axis];
      f(text.name.c_str(), ReferenceGain{axis, kReferenceGains[i].member}, text.doc.c_str(), gain);
    }
  }
  f("checkpoint_every", &TrainConfig::checkpoint_every, "env steps between checkpoints, steps (0 = only at the end)",
    steps);
  f("seed", &TrainConfig::seed, "seeds the networks, the environment and the replay sampling", seed);
  f("threads", &TrainConfig::threads, "torch intra-op threads", Rule{Range{1, 256}});
}

template <class F>
void for_each_output_field(F&& f) {
  using namespace rule;
  f("run_dir", &OutputConfig::run_dir, "where the run's files go, path", text);
  f("progress", &OutputConfig::progress, "live progress line on stderr", flag);
}

// Their values are checked against the model fields they name (make_context).
template <class F>
void for_each_context_field(F&& f) {
  using namespace rule;
  f("fields", &ContextConfig::fields, "model field names (real-valued), in input order", any);
  f("low", &ContextConfig::low, "lowest value of each field, in its unit", any);
  f("high", &ContextConfig::high, "highest value of each field, in its unit", any);
  f("log", &ContextConfig::log, "per field: drawn uniformly in log (empty = all linear)", any);
}

// The env section: the model's own list, with its ranges.
template <class F>
void for_each_env_field(F&& f) {
  pendulum::for_each_field(
      [&](const char* name, auto member, const char* doc, const pendulum::Range& r) { f(name, member, doc, Rule{r}); });
}

// Calls f(section name, section of c, its field list) for every section, in file order.
template <class C, class F>
void for_each_section(C& c, F&& f) {
  f("env", c.env, [](auto&& g) { for_each_env_field(g); });
  f("agent", c.agent, [](auto&& g) { for_each_agent_field(g); });
  f("train", c.train, [](auto&& g) { for_each_train_field(g); });
  f("output", c.output, [](auto&& g) { for_each_output_field(g); });
  f("context", c.context, [](auto&& g) { for_each_context_field(g); });
}

}  // namespace trainer
