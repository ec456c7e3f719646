#include "run/trainer.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>

#include "agent/agent.hpp"
#include "run/atomic_file.hpp"
#include "run/checkpoint.hpp"
#include "run/evaluation.hpp"
#include "run/exploration.hpp"
#include "run/replay.hpp"
#include "run/run_log.hpp"
#include "pendulum/environment.hpp"
#include "pendulum/learning/mlp_file.hpp"
#include "pendulum/learning/n_step.hpp"

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace trainer {
namespace {

volatile std::sig_atomic_t g_interrupted = 0;
void on_interrupt(int) { g_interrupted = 1; }

class Trainer {
 public:
  Trainer(const Config& c, const RunOptions& o)
      : cfg_(c),
        opt_(o),
        dir_(o.run_dir),
        context_(make_context(c)),
        context_rng_(static_cast<std::uint64_t>(c.train.seed) * 0x9E3779B97F4A7C15ULL + 3),
        context_values_(context_.values(c.env)),
        context_inputs_(context_.inputs(c.env)),
        env_(c.env, static_cast<std::uint64_t>(c.train.seed)),
        agent_((torch::manual_seed(static_cast<std::uint64_t>(c.train.seed)), c),
               c.env.observation_dim() + context_.size()),
        obs_dim_(agent_.replay_obs_dim()),
        replay_(c.agent, obs_dim_, c.env.action_dim()),
        nstep_(c.agent.n_step, c.agent.gamma),
        explore_rng_(static_cast<std::uint64_t>(c.train.seed) * 0x9E3779B97F4A7C15ULL + 1),
        replay_rng_(static_cast<std::uint64_t>(c.train.seed) * 0x9E3779B97F4A7C15ULL + 2),
        noise_(c.agent),
        obs_(with_context(env_.observation())) {
    if (!c.train.init_gain.empty()) agent_.start_linear(c.train.init_gain, c.env.observation_dim());
  }

  int run() {
    const bool resumed = opt_.resume && fs::exists(dir_ / "checkpoint.pt");
    if (resumed) {
      load_checkpoint();
      if (step_ >= cfg_.train.total_steps) {
        std::cerr << dir_.string() << " is already complete (" << step_ << " of " << cfg_.train.total_steps
                  << " steps); nothing to do\n";
        return 0;
      }
    }
    log_.open(dir_ / "log.jsonl", resume_log_bytes_, !resumed);
    timing_.open(dir_ / "timing.jsonl", resume_timing_bytes_, !resumed);
    policy_ = agent_.export_actor();

    const auto& t = cfg_.train;
    if (!resumed) {
      obs_ = reset_env(static_cast<std::int64_t>(t.seed));
      pd_ = evaluate_classical(cfg_.env, t.reference, t.eval_episodes, t.eval_seconds, t.eval_seed);
      log_.write(reference_record(t.reference, cfg_.env.axes(), pd_));
    }
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    start_ = Clock::now();
    start_step_ = step_;
    last_progress_ = start_;
    const bool tty = isatty(STDERR_FILENO);

    try {
      while (step_ < t.total_steps) {
        if (step_ == opt_.kill_at_step) _exit(137);  // abrupt, no cleanup: what SIGKILL leaves behind
        env_step();
        ++step_;
        if (step_ > t.learning_starts && step_ % t.train_freq == 0) {
          for (int g = 0; g < t.gradient_steps; ++g) train_step();
        }
        if (step_ % t.eval_every == 0 || step_ == t.total_steps) run_eval(tty);
        if ((t.checkpoint_every > 0 && step_ % t.checkpoint_every == 0) || step_ == t.total_steps) save_checkpoint();
        if (cfg_.output.progress && tty) progress(false);
        if (g_interrupted) {
          save_checkpoint();
          if (tty) std::cerr << '\n';
          std::cerr << "interrupted at step " << step_ << "; checkpoint saved. Continue with --resume "
                    << dir_.string() << "\n";
          return 130;
        }
      }
    } catch (const NonFiniteError& e) {
      if (tty) std::cerr << '\n';
      std::cerr << "error: " << e.what() << " at env step " << step_ << "; the run stopped. "
                << (last_checkpoint_ >= 0 ? "Last good checkpoint: step " + std::to_string(last_checkpoint_)
                                          : std::string("No checkpoint was written yet"))
                << " in " << (dir_ / "checkpoint.pt").string() << "\n";
      return 3;
    }
    if (cfg_.output.progress && tty) {
      progress(true);
      std::cerr << '\n';
    }
    write_summary();
    return 0;
  }

 private:
  using Clock = std::chrono::steady_clock;

  // The network's observation: the model's, then the context's normalised values.
  pendulum::Observation with_context(const pendulum::Observation& model_obs) const {
    pendulum::Observation x(model_obs);
    x.insert(x.end(), context_inputs_.begin(), context_inputs_.end());
    return x;
  }
  // The model of this episode's context, drawn from its own stream (nothing without context).
  void draw_context() {
    if (context_.empty()) return;
    context_.sample(context_rng_, context_values_.data());
    use_context();
  }
  void use_context() {
    env_.set_params(context_.apply(cfg_.env, context_values_.data()));
    context_.normalise(context_values_.data(), context_inputs_.data());
  }
  // An episode's start: its context, then the initial state (reseeded with seed >= 0).
  pendulum::Observation reset_env(std::int64_t seed = -1) {
    draw_context();
    return with_context(seed >= 0 ? env_.reset(static_cast<std::uint64_t>(seed)) : env_.reset());
  }

  void env_step() {
    const auto& t = cfg_.train;
    double action[pendulum::Model::kMaxActionDim];
    const int m = env_.model().action_dim();
    if (step_ < t.learning_starts && t.random_phase == "uniform") {
      for (int j = 0; j < m; ++j) action[j] = explore_rng_.uniform(-1.0, 1.0);
    } else {
      if (m == 1) {
        action[0] = policy_.forward_scalar(obs_.data());
      } else {
        policy_.forward(obs_.data(), action);
      }
      for (int j = 0; j < m; ++j) action[j] = std::clamp(action[j] + noise_.sample(explore_rng_, j), -1.0, 1.0);
    }
    for (int j = 0; j < m; ++j) {
      if (!std::isfinite(action[j])) throw NonFiniteError("non-finite action");
    }
    float before[pendulum::kMaxAxes * kPrivilegedDim];  // the pre-step true state, for an asymmetric critic only
    const int privileged = kPrivilegedDim * m;
    if (cfg_.agent.critic_state) privileged_state(env_.state(), before);
    const pendulum::StepResult& r = env_.step(action);
    const auto& out = r.outcome;
    const auto& a = cfg_.agent;
    const double shaped = out.reward + a.alive_bonus - (out.terminated ? a.termination_penalty : 0.0);
    pendulum::Transition tr;
    tr.obs.assign(obs_.begin(), obs_.end());
    tr.action.assign(action, action + m);
    tr.reward = static_cast<float>(a.reward_scale * shaped);
    if (step_ == opt_.nan_reward_at_step) tr.reward = std::numeric_limits<float>::quiet_NaN();
    const pendulum::Observation next = with_context(r.observation);  // the episode's context still
    tr.next_obs.assign(next.begin(), next.end());
    if (a.critic_state) {  // the replay row's tail: the true state, for the critic only
      tr.obs.insert(tr.obs.end(), before, before + privileged);
      tr.next_obs.resize(tr.next_obs.size() + privileged);
      privileged_state(env_.state(), tr.next_obs.data() + next.size());
    }
    tr.terminated = out.terminated;
    tr.truncated = out.truncated && !out.terminated;
    nstep_.push(std::move(tr), [&](const pendulum::Transition& x) { replay_.add(x); });
    episode_return_ += out.reward;
    ++episode_length_;
    obs_ = next;
    if (out.terminated || out.truncated) {
      ++episode_;
      ordered_json line{{"type", "episode"},
                        {"step", step_ + 1},
                        {"episode", episode_},
                        {"return", round_sig(episode_return_)},
                        {"length", episode_length_},
                        {"terminated", out.terminated}};
      if (!context_.empty()) {  // the episode's parameters, in context.fields' order
        ordered_json values = ordered_json::array();
        for (double v : context_values_) values.push_back(round_sig(v));
        line["context"] = values;
      }
      log_.write(line);
      episode_return_ = 0.0;
      episode_length_ = 0;
      noise_.reset();
      obs_ = reset_env();
    }
  }

  void train_step() {
    const auto& a = cfg_.agent;
    if (replay_.size() < static_cast<std::size_t>(a.batch_size)) return;
    if (a.lr_schedule == "linear") {
      agent_.set_lr_factor(1.0 - static_cast<double>(step_) / static_cast<double>(cfg_.train.total_steps));
    }
    replay_.sample(a.batch_size, step_, cfg_.train.total_steps, replay_rng_, batch_);
    const UpdateStats s = agent_.update(batch_, replay_rng_, replay_.td_errors(), step_ > cfg_.train.actor_starts);
    replay_.reprioritize(batch_);
    critic_loss_sum_ += s.critic_loss;
    ++critic_loss_count_;
    if (s.actor_updated) {
      actor_loss_last_ = s.actor_loss;
      policy_ = agent_.export_actor();
    }
  }

  void run_eval(bool tty) {
    const auto& t = cfg_.train;
    // At env's own values, whatever the context: evaluations stay comparable over a run.
    const EvalResult e = evaluate_mlp(cfg_.env, policy_, t.eval_episodes, t.eval_seconds, t.eval_seed,
                                      context_.inputs(cfg_.env));
    last_eval_ = e;
    have_eval_ = true;
    const Losses losses{critic_loss_count_ ? critic_loss_sum_ / critic_loss_count_ : 0.0, actor_loss_last_,
                        agent_.updates()};
    log_.write(eval_record(step_, t.eval_episodes, e, pd_, losses, t.cost_floor));
    critic_loss_sum_ = 0.0;
    critic_loss_count_ = 0;
    timing_.write(ordered_json{{"step", step_}, {"wall_s", wall_s()}, {"peak_rss_mb", peak_rss_mb()}});
    pendulum::save_mlp((dir_ / "actor_last.txt").string(), policy_);
    // Best: survive most, then cost least.
    if (!have_best_ || e.survival > best_.survival ||
        (e.survival == best_.survival && e.mean_cost < best_.mean_cost)) {
      best_ = e;
      best_step_ = step_;
      have_best_ = true;
      pendulum::save_mlp((dir_ / "actor_best.txt").string(), policy_);
    }
    if (cfg_.output.progress && !tty) std::cerr << eval_line(step_, t.total_steps, e, pd_, t.cost_floor) << "\n";
  }

  void progress(bool force) {
    const auto now = Clock::now();
    if (!force && now - last_progress_ < std::chrono::milliseconds(250)) return;
    last_progress_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? (step_ - start_step_) / elapsed : 0.0;
    std::cerr << progress_line(step_, cfg_.train.total_steps, episode_, have_eval_ ? &last_eval_ : nullptr, pd_, rate,
                               cfg_.train.cost_floor)
              << std::flush;
  }

  // Everything a resumed run needs, listed once: save_checkpoint and load_checkpoint both walk
  // this list (checkpoint.hpp).
  template <class V>
  void visit(V& v) {
    agent_.visit(v);
    v("step", step_);
    v("episode", episode_);
    v("episode_return", episode_return_);
    v("episode_length", episode_length_);
    checkpoint::derived(v, "log_bytes", log_.bytes(), [&](std::uintmax_t b) { resume_log_bytes_ = b; });
    checkpoint::derived(v, "timing_bytes", timing_.bytes(), [&](std::uintmax_t b) { resume_timing_bytes_ = b; });
    checkpoint::derived(v, "wall_s", wall_s(), [&](double w) { wall_before_ = w; });
    if (!context_.empty()) {  // before the environment: its state is sized by the context's model
      v("context_values", std::span(context_values_));
      v("rng_context", context_rng_);
      if constexpr (V::loads) use_context();
    }
    checkpoint::visit_environment(v, "env", env_);
    v("rng_explore", explore_rng_);
    v("rng_replay", replay_rng_);
    v("obs", std::span(obs_));
    for (int axis = 0; axis < cfg_.env.axes(); ++axis) {  // ou_state, ou_state_ml
      v(pendulum::suffixed_name("ou_state", axis).c_str(), noise_.state[axis]);
    }
    visit_eval(v, "pd", pd_);
    v("have_best", have_best_);
    visit_eval(v, "best", best_);
    v("best_step", best_step_);
    v("critic_loss_sum", critic_loss_sum_);
    v("critic_loss_count", critic_loss_count_);
    v("actor_loss_last", actor_loss_last_);
    checkpoint::visit_n_step(v, "nstep_pending", nstep_, obs_dim_, cfg_.env.action_dim());
    replay_.visit(v);
  }

  void save_checkpoint() {
    checkpoint::Saver saver;
    visit(saver);
    saver.save(dir_ / "checkpoint.pt");
    last_checkpoint_ = step_;
  }

  void load_checkpoint() {
    checkpoint::Loader loader(dir_ / "checkpoint.pt");
    visit(loader);
    last_checkpoint_ = step_;
    if (step_ < cfg_.train.total_steps) std::cerr << "resuming " << dir_.string() << " from step " << step_ << "\n";
  }

  // Wall clock of the whole run so far, over every session.
  double wall_s() const { return wall_before_ + std::chrono::duration<double>(Clock::now() - start_).count(); }

  void write_summary() {
    const double wall = wall_s();
    ordered_json j{{"total_steps", step_},
                   {"episodes", episode_},
                   {"updates", agent_.updates()},
                   {"wall_s", wall},
                   {"steps_per_s_this_session",
                    (step_ - start_step_) / std::max(1e-9, std::chrono::duration<double>(Clock::now() - start_).count())},
                   {"peak_rss_mb", peak_rss_mb()},
                   {"threads", cfg_.train.threads},
                   {"pd_mean_cost", pd_.mean_cost},
                   {"final", {{"survival", last_eval_.survival},
                              {"mean_cost", last_eval_.mean_cost},
                              {"cost_vs_pd", cost_vs_reference(last_eval_, pd_)},
                              {"cop_rms_mm", last_eval_.cop_rms_mm},
                              {"cop_velocity_mm_s", last_eval_.cop_velocity_mm_s}}},
                   {"best", {{"step", best_step_}, {"survival", best_.survival}, {"mean_cost", best_.mean_cost}}},
                   {"delivered", "actor_" + cfg_.train.deliver + ".txt"}};
    write_atomically(dir_ / "summary.json", j.dump(2) + "\n");
    const bool best = cfg_.train.deliver == "best";
    const EvalResult& delivered = best ? best_ : last_eval_;
    std::cerr << "done: " << step_ << " steps in " << format_duration(wall) << "; the delivered policy (actor_"
              << cfg_.train.deliver << ".txt, step " << (best ? best_step_ : step_) << ") survives "
              << 100 * delivered.survival << "% at " << delivered.mean_cost / std::max(1e-300, pd_.mean_cost)
              << "x the reference's cost";
    if (cfg_.train.cost_floor > 0) std::cerr << " (" << delivered.mean_cost / cfg_.train.cost_floor << "x the floor)";
    std::cerr << ". Files in " << dir_.string() << "\n";
  }

  Config cfg_;
  RunOptions opt_;
  fs::path dir_;
  pendulum::Context context_;
  pendulum::Rng context_rng_;
  std::vector<double> context_values_, context_inputs_;  // this episode's parameters, and as network inputs
  pendulum::Environment env_;
  Agent agent_;
  int obs_dim_;
  Replay replay_;
  pendulum::NStepAccumulator nstep_;
  pendulum::Rng explore_rng_, replay_rng_;
  ActionNoise noise_;
  pendulum::TransitionBatch batch_;
  pendulum::Mlp policy_;
  pendulum::Observation obs_{};
  LogFile log_, timing_;
  std::int64_t step_ = 0, episode_ = 0, episode_length_ = 0, start_step_ = 0, last_checkpoint_ = -1;
  double episode_return_ = 0.0, wall_before_ = 0.0;
  std::uintmax_t resume_log_bytes_ = 0, resume_timing_bytes_ = 0;  // the logs' lengths at the loaded checkpoint
  EvalResult pd_, last_eval_, best_;
  bool have_eval_ = false, have_best_ = false;
  std::int64_t best_step_ = -1;
  double critic_loss_sum_ = 0.0, actor_loss_last_ = 0.0;
  std::int64_t critic_loss_count_ = 0;
  Clock::time_point start_, last_progress_;
};

}  // namespace

int run_training(const Config& config, const RunOptions& options) {
  torch::set_num_threads(config.train.threads);
  Trainer t(config, options);
  return t.run();
}

}  // namespace trainer
