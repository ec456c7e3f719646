// The training loop, evaluation, logs and checkpoints. No torch in this header.
#pragma once

#include <cstdint>
#include <string>

#include "config.hpp"
#include "pendulum/learning/mlp.hpp"
#include "pendulum/model/params.hpp"

namespace trainer {

struct RunOptions {
  std::string run_dir;
  bool resume = false;           // continue from run_dir/checkpoint.pt
  std::int64_t kill_at_step = -1;  // tests only: _exit(137) at this step, as SIGKILL would
};

// What a deterministic evaluation of a policy measured (noise on, no exploration noise).
struct EvalResult {
  double survival = 0.0;           // fraction of episodes that did not fall
  double mean_cost = 0.0;          // mean of -reward per step over all steps taken
  double cop_rms_mm = 0.0;         // raw COP RMS after the first 5 s, mean over surviving episodes, mm
  double cop_velocity_mm_s = 0.0;  // raw COP mean velocity, same episodes, mm/s
  double mean_fall_time_s = 0.0;   // over fallen episodes, s (0 when none fell)
};

// Episodes of eval_seconds from seeds eval_seed .. eval_seed + episodes - 1.
EvalResult evaluate_mlp(const pendulum::Params& params, const pendulum::Mlp& policy, int episodes, double seconds,
                        std::int64_t eval_seed);
EvalResult evaluate_pd(const pendulum::Params& params, int episodes, double seconds, std::int64_t eval_seed);

// Runs (or resumes) training; returns the process exit status.
int run_training(const Config& config, const RunOptions& options);

}  // namespace trainer
