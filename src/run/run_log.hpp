// A run's records: log.jsonl and timing.jsonl (JSON lines that a resumed run cuts back to its
// checkpoint), the records they hold, and the progress lines on stderr. No torch here.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "run/evaluation.hpp"

namespace trainer {

// JSON-lines file whose length at each checkpoint is recorded, so a resumed run can cut
// it back to exactly what the checkpoint had seen.
class LogFile {
 public:
  // Starts the file empty (truncate, or none there yet), or cuts it to keep_bytes.
  void open(const std::filesystem::path& path, std::uintmax_t keep_bytes, bool truncate);
  void write(const nlohmann::ordered_json& j);
  std::uintmax_t bytes() { return static_cast<std::uintmax_t>(os_.tellp()); }

 private:
  std::ofstream os_;
};

double round_sig(double x);          // to 10 significant digits, as the logs hold numbers
std::string format_duration(double s);  // "42 s", "3.5 min", "1.2 h"
double peak_rss_mb();                // the process's peak resident memory, MB

// An evaluation's mean cost as a multiple of the reference controller's (0 without one).
inline double cost_vs_reference(const EvalResult& e, const EvalResult& reference) {
  return reference.mean_cost > 0 ? e.mean_cost / reference.mean_cost : 0.0;
}

// The log's first record: the classical reference controller's gains and what it measured.
nlohmann::ordered_json reference_record(const ClassicalGains& gains, int axes, const EvalResult& r);

// An evaluation's record, with the losses since the last one.
struct Losses {
  double critic_mean;  // mean critic loss over the updates since the last evaluation
  double actor_last;   // the last actor update's loss
  std::int64_t updates;  // updates so far
};
// cost_floor > 0 adds the cost as a multiple of it (cost_vs_floor; train.cost_floor).
nlohmann::ordered_json eval_record(std::int64_t step, int episodes, const EvalResult& e, const EvalResult& reference,
                                   const Losses& losses, double cost_floor = 0.0);

// The line an evaluation prints where stderr is not a terminal.
std::string eval_line(std::int64_t step, std::int64_t total_steps, const EvalResult& e, const EvalResult& reference,
                      double cost_floor = 0.0);
// The live progress line on a terminal (starts with a carriage return); last: the latest
// evaluation, or null before the first; rate in steps/s.
std::string progress_line(std::int64_t step, std::int64_t total_steps, std::int64_t episodes, const EvalResult* last,
                          const EvalResult& reference, double rate, double cost_floor = 0.0);

}  // namespace trainer
