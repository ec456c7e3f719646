#include "evaluation.hpp"

#include <cmath>

#include "pendulum/model/model.hpp"
#include "pendulum/policy.hpp"
#include "pendulum/simulate.hpp"

namespace trainer {
namespace {

template <class Policy>
EvalResult evaluate(const pendulum::Params& params, Policy&& policy, int episodes, double seconds,
                    std::int64_t eval_seed) {
  const pendulum::Model model(params);
  const int n_steps = static_cast<int>(std::lround(seconds / params.dt));
  const int skip = static_cast<int>(std::lround(5.0 / params.dt));
  EvalResult r;
  double cost = 0.0, falls_time = 0.0;
  long steps = 0;
  int survived = 0;
  for (int e = 0; e < episodes; ++e) {
    pendulum::Rng rng(static_cast<std::uint64_t>(eval_seed + e));
    const pendulum::State initial = model.initial_state(rng);
    const pendulum::Trajectory tr = pendulum::simulate(model, policy, n_steps, initial, rng);
    for (double rew : tr.reward) cost -= rew;
    steps += static_cast<long>(tr.size());
    if (tr.terminated) {
      falls_time += tr.size() * params.dt;
      continue;
    }
    ++survived;
    double mean = 0.0, path = 0.0;
    const int n = static_cast<int>(tr.size()) - skip;
    for (int k = skip; k < static_cast<int>(tr.size()); ++k) mean += tr.cop[k];
    mean /= n;
    double ss = 0.0;
    for (int k = skip; k < static_cast<int>(tr.size()); ++k) {
      ss += (tr.cop[k] - mean) * (tr.cop[k] - mean);
      if (k > skip) path += std::abs(tr.cop[k] - tr.cop[k - 1]);
    }
    r.cop_rms_mm += 1e3 * std::sqrt(ss / n);
    r.cop_velocity_mm_s += 1e3 * path / (n * params.dt);
  }
  r.survival = static_cast<double>(survived) / episodes;
  r.mean_cost = steps ? cost / steps : 0.0;
  if (survived) {
    r.cop_rms_mm /= survived;
    r.cop_velocity_mm_s /= survived;
  }
  if (survived < episodes) r.mean_fall_time_s = falls_time / (episodes - survived);
  return r;
}

}  // namespace

EvalResult evaluate_mlp(const pendulum::Params& params, const pendulum::Mlp& policy, int episodes, double seconds,
                        std::int64_t eval_seed) {
  return evaluate(params, pendulum::MlpPolicy{&policy}, episodes, seconds, eval_seed);
}

EvalResult evaluate_pd(const pendulum::Params& params, int episodes, double seconds, std::int64_t eval_seed) {
  const double mgl = params.mass * params.gravity * params.length;
  return evaluate(params, pendulum::LinearFeedbackPolicy{1.3 * mgl, 0.3 * mgl, params.tau_max}, episodes, seconds,
                  eval_seed);
}

}  // namespace trainer
