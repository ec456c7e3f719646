#include "run/run_log.hpp"

#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace fs = std::filesystem;
using nlohmann::ordered_json;

namespace trainer {

void LogFile::open(const fs::path& path, std::uintmax_t keep_bytes, bool truncate) {
  if (truncate || !fs::exists(path)) {
    std::ofstream(path, std::ios::trunc);
  } else {
    fs::resize_file(path, keep_bytes);
  }
  os_.open(path, std::ios::app);
  if (!os_) throw std::runtime_error("cannot open log " + path.string());
}

void LogFile::write(const ordered_json& j) {
  os_ << j.dump() << '\n';
  os_.flush();
}

double round_sig(double x) {
  if (x == 0.0 || !std::isfinite(x)) return x;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return std::strtod(buf, nullptr);
}

std::string format_duration(double s) {
  char buf[32];
  if (s < 90) std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 5400) std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  return buf;
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

ordered_json reference_record(const ClassicalGains& gains, int axes, const EvalResult& r) {
  ordered_json ref{{"type", "reference"}, {"controller", gains[0].ki == 0.0 ? "pd" : "pid"}};
  for (int axis = 0; axis < axes; ++axis) {  // kp_over_mgl, ..., then kp_ml_over_mgl, ...
    const pendulum::AxisGains& g = gains[static_cast<std::size_t>(axis)];
    ref[std::string(pendulum::suffixed_name("kp", axis).c_str()) + "_over_mgl"] = g.kp;
    ref[std::string(pendulum::suffixed_name("kd", axis).c_str()) + "_over_mgl_s"] = g.kd;
    if (g.ki != 0.0) ref[std::string(pendulum::suffixed_name("ki", axis).c_str()) + "_over_mgl_per_s"] = g.ki;
  }
  ref.update(ordered_json{{"survival", r.survival},
                          {"mean_cost", round_sig(r.mean_cost)},
                          {"cop_rms_mm", round_sig(r.cop_rms_mm)},
                          {"cop_velocity_mm_s", round_sig(r.cop_velocity_mm_s)}});
  return ref;
}

ordered_json eval_record(std::int64_t step, int episodes, const EvalResult& e, const EvalResult& reference,
                         const Losses& losses, double cost_floor) {
  ordered_json record{{"type", "eval"},
                      {"step", step},
                      {"episodes", episodes},
                      {"survival", e.survival},
                      {"mean_cost", round_sig(e.mean_cost)},
                      {"cost_vs_pd", round_sig(cost_vs_reference(e, reference))},
                      {"cop_rms_mm", round_sig(e.cop_rms_mm)},
                      {"cop_velocity_mm_s", round_sig(e.cop_velocity_mm_s)},
                      {"mean_fall_time_s", round_sig(e.mean_fall_time_s)},
                      {"critic_loss", round_sig(losses.critic_mean)},
                      {"actor_loss", round_sig(losses.actor_last)},
                      {"updates", losses.updates}};
  if (cost_floor > 0) record["cost_vs_floor"] = round_sig(e.mean_cost / cost_floor);
  return record;
}

namespace {
// ", 3.21x floor", or nothing without a floor.
std::string floor_text(const EvalResult& e, double cost_floor) {
  if (!(cost_floor > 0)) return "";
  char buf[48];
  std::snprintf(buf, sizeof buf, ", %.2fx floor", e.mean_cost / cost_floor);
  return buf;
}
}  // namespace

std::string eval_line(std::int64_t step, std::int64_t total_steps, const EvalResult& e, const EvalResult& reference,
                      double cost_floor) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "step %lld/%lld  eval: survive %.0f%%, cost %.3g (%.2fx reference%s), COP RMS %.2f mm",
                static_cast<long long>(step), static_cast<long long>(total_steps), 100 * e.survival, e.mean_cost,
                cost_vs_reference(e, reference), floor_text(e, cost_floor).c_str(), e.cop_rms_mm);
  return buf;
}

std::string progress_line(std::int64_t step, std::int64_t total_steps, std::int64_t episodes, const EvalResult* last,
                          const EvalResult& reference, double rate, double cost_floor) {
  const double eta = rate > 0 ? (total_steps - step) / rate : 0.0;
  char evalbuf[128] = "no eval yet";
  if (last) {
    std::snprintf(evalbuf, sizeof evalbuf, "eval: survive %.0f%%, cost %.2fx reference%s", 100 * last->survival,
                  cost_vs_reference(*last, reference), floor_text(*last, cost_floor).c_str());
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "\r\033[Kstep %lld/%lld  episodes %lld  %s  %.0f steps/s  ETA %s",
                static_cast<long long>(step), static_cast<long long>(total_steps), static_cast<long long>(episodes),
                evalbuf, rate, format_duration(eta).c_str());
  return buf;
}

}  // namespace trainer
