// ./build/train --config cfg.json [--set SECTION.KEY=VALUE ...] [--run-dir DIR] [--overwrite]
// ./build/train --resume RUN_DIR
// ./build/train --dump-config
#include <malloc.h>

#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "run/atomic_file.hpp"
#include "config/config.hpp"
#include "run/run_directory.hpp"
#include "run/trainer.hpp"

namespace fs = std::filesystem;

namespace {

const char* kUsage =
    "usage: train --config FILE [--set SECTION.KEY=VALUE ...] [--run-dir DIR] [--overwrite]\n"
    "       train --resume RUN_DIR\n"
    "       train [--config FILE] [--set SECTION.KEY=VALUE ...] --dump-config\n"
    "\n"
    "Trains a DDPG/TD3 controller for the stance model (shared/spec/model.md).\n"
    "  --config FILE   JSON config; sections env, agent, train, output. Missing keys take\n"
    "                  the defaults that --dump-config prints.\n"
    "  --set K=V       override one config key after the file, validated like it;\n"
    "                  repeatable. V is JSON (0.1, true, [64,64]) or a bare string (td3):\n"
    "                  --set env.filter_factor=0.1 --set agent.algorithm=td3\n"
    "  --run-dir DIR   output directory (overrides output.run_dir)\n"
    "  --overwrite     replace an existing run directory (one that holds the config.json\n"
    "                  train writes); any other non-empty directory is left alone\n"
    "  --resume DIR    continue a killed or interrupted run from its last checkpoint\n"
    "  --dump-config   print the full default config and exit; with --config FILE, that\n"
    "                  config resolved (presets applied, defaults filled in)\n";

int usage_error(const std::string& msg) {
  std::cerr << "error: " << msg << " (see train --help)\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  // Mini-batch tensors of 64-256 KiB are allocated and freed every update; glibc would
  // serve each from a fresh mmap and page-fault it in. Keep them on the heap instead.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string config_path, run_dir, resume_dir;
  std::vector<std::string> overrides;
  bool overwrite = false, dump = false;
  std::int64_t kill_at = -1, nan_reward_at = -1;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a == "--config") {
      if (!value(config_path)) return usage_error("--config needs a file");
    } else if (a == "--set") {
      std::string v;
      if (!value(v)) return usage_error("--set needs SECTION.KEY=VALUE");
      overrides.push_back(v);
    } else if (a == "--run-dir") {
      if (!value(run_dir)) return usage_error("--run-dir needs a directory");
    } else if (a == "--resume") {
      if (!value(resume_dir)) return usage_error("--resume needs a run directory");
    } else if (a == "--overwrite") {
      overwrite = true;
    } else if (a == "--dump-config") {
      dump = true;
    } else if (a == "--kill-at-step") {  // tests only: simulate SIGKILL at a given step
      std::string v;
      if (!value(v)) return usage_error("--kill-at-step needs a step");
      kill_at = std::stoll(v);
    } else if (a == "--nan-reward-at-step") {  // tests only: a diverging run's non-finite reward
      std::string v;
      if (!value(v)) return usage_error("--nan-reward-at-step needs a step");
      nan_reward_at = std::stoll(v);
    } else {
      return usage_error("unknown argument '" + a + "'");
    }
  }
  if (dump) {
    try {  // the given config resolved: presets and overrides applied, every default filled in
      std::cout << trainer::config_to_json(config_path.empty()
                                               ? trainer::parse_config("{}", "defaults", overrides)
                                               : trainer::load_config(config_path, overrides));
      return 0;
    } catch (const trainer::ConfigError& e) {
      std::cerr << "error: " << e.what() << "\n";
      return 2;
    }
  }

  trainer::Config config;
  trainer::RunOptions options;
  options.kill_at_step = kill_at;
  options.nan_reward_at_step = nan_reward_at;
  try {
    if (!resume_dir.empty()) {
      if (!config_path.empty() || overwrite || !overrides.empty()) {
        return usage_error("--resume takes no --config, --set or --overwrite");
      }
      if (!fs::is_directory(resume_dir)) return usage_error("run directory '" + resume_dir + "' does not exist");
      config = trainer::load_config((fs::path(resume_dir) / "config.json").string());
      options.run_dir = resume_dir;
      options.resume = true;
    } else {
      if (config_path.empty()) return usage_error("give --config FILE, --resume RUN_DIR or --dump-config");
      config = trainer::load_config(config_path, overrides);
      trainer::validate_for_training(config);
      if (!run_dir.empty()) config.output.run_dir = run_dir;
      options.run_dir = config.output.run_dir;
      const fs::path dir(options.run_dir);
      if (fs::exists(dir) && !(fs::is_directory(dir) && fs::is_empty(dir))) {
        if (!overwrite) {
          return usage_error("run directory '" + options.run_dir +
                             "' already exists; pass --overwrite to replace it or --resume to continue it");
        }
        if (!fs::is_directory(dir)) return usage_error("'" + options.run_dir + "' exists and is not a directory");
        if (!trainer::is_run_directory(dir)) {
          return usage_error("--overwrite refuses '" + options.run_dir +
                             "': not a run directory (it has no config.json with env, agent, train and output "
                             "sections); nothing was deleted");
        }
        fs::remove_all(dir);
      }
      fs::create_directories(dir);
      trainer::write_atomically(dir / "config.json", trainer::config_to_json(config));
    }
  } catch (const trainer::ConfigError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const fs::filesystem_error& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  try {
    return trainer::run_training(config, options);
  } catch (const std::exception& e) {
    std::cerr << "\nerror: " << e.what() << "\n";
    return 1;
  }
}
