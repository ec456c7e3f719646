// The training loop and its logs (evaluation.hpp evaluates, checkpoint.hpp checkpoints).
// No torch in this header.
#pragma once

#include <cstdint>
#include <string>

#include "config/config.hpp"

namespace trainer {

struct RunOptions {
  std::string run_dir;
  bool resume = false;           // continue from run_dir/checkpoint.pt
  std::int64_t kill_at_step = -1;  // tests only: _exit(137) at this step, as SIGKILL would
  // tests only: the transition of this step is stored with a NaN reward, which a sane config
  // cannot produce, so that the non-finite loss it leads to stops the run as divergence would
  std::int64_t nan_reward_at_step = -1;
};

// Runs (or resumes) training; returns the process exit status.
int run_training(const Config& config, const RunOptions& options);

}  // namespace trainer
