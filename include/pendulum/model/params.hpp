// Model parameters: constant for the lifetime of an environment (the "model" half of
// the model/state split). Equations and defaults: shared/spec/model.md.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <iterator>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "pendulum/model/axis.hpp"

namespace pendulum {

inline constexpr double kPi = 3.14159265358979323846;

// What each axis has for itself: its passive ankle (or hip) mechanics, torque limit, motor noise,
// slow disturbance, sensory noise, fall limit and reset range. Params is the AP axis's (its base)
// plus the other axes' (Params::other_axes); the list of these fields is kAxisFields.
struct AxisParams {
  double damping = 0.8;      // passive ankle damping b, N m s/rad
  double stiffness = 8.0;    // passive ankle stiffness k, N m/rad
  double tau_max = 300.0;                    // torque at action +-1, N m
  double noise_amplitude = 6.324555320336759;  // motor noise SD c, N m (sqrt(40))
  double slow_disturbance = 0.0;     // SD c_slow of the slow disturbance torque z, N m (0 = off)
  double slow_time_constant = 10.0;  // correlation time T_slow of z, s
  double sensory_noise_theta = 0.0;  // SD s_theta of white noise on the seen lean, rad
  double sensory_noise_omega = 0.0;  // SD s_omega of white noise on the seen angular velocity, rad/s
  // On foam (Params::on_foam) the non-visual channel has a further, independent noise: a
  // compliant surface degrades the ankle's and the sole's sense of the body's lean.
  double foam_noise_theta = 0.0;     // SD of the foam's noise on the non-visual lean, rad
  double foam_noise_omega = 0.0;     // SD of the foam's noise on the non-visual angular velocity, rad/s
  double theta_max = kPi / 8.0;     // termination when |theta| exceeds this, rad
  double theta0_max = 5.0 * kPi / 180.0;  // reset draws theta_0 ~ U(-theta0_max, theta0_max), rad
  double omega0_max = 0.0625;       // reset draws omega_0 ~ U(-omega0_max, omega0_max), rad/s
};

// The model's parameters. The inherited AxisParams are the AP axis's.
struct Params : AxisParams {
  // Body and ankle, spec "Body and ankle".
  double mass = 65.0;        // body mass above the ankle, kg
  double length = 1.1;       // ankle to centre of mass, m
  double gravity = 9.8;      // gravitational acceleration, m/s^2
  double inertia = 0.0;      // moment of inertia about the ankle, kg m^2; 0 = point mass m*l^2
  // Torque channel, spec "Controller torque, noise and filter".
  double filter_factor = 0.83;               // first-order filter lambda, dimensionless in (0, 1]
  double muscle_time_constant = 0.0;         // T_m, s; > 0 replaces filter_factor by 1 - exp(-dt/T_m)
  int muscle_order = 1;  // 1: one first-order stage; 2: two in series, the critically damped twitch (torque.hpp)
  // Sensory feedback and slow disturbance, spec "Sensory feedback and slow disturbance".
  double sensory_delay = 0.0;        // the controller sees the state of round(sensory_delay/dt) steps ago, s
  double sensory_noise_time_constant = 0.0;  // correlation time of the sensory noise, s (0 = white)
  // Vision and tremor, beyond the spec: a visual channel fused with the one above by reliability
  // (inverse variance, seen_noise()),
  double visual_noise_theta = 0.0;   // SD of the visual channel's lean estimate, rad (0 = no visual channel)
  double visual_noise_omega = 0.0;   // SD of its angular-velocity estimate, rad/s (0 = no visual channel)
  double visual_extra_delay = 0.0;   // the visual channel's delay beyond sensory_delay, s (sensor.hpp)
  bool eyes_closed = false;          // the visual channel is off: the controller has the other channel only
  // Weight of that channel in the seen lean and angular velocity with the eyes closed: 1 gives it
  // vision's weight too (full reweighting, as in Peterka 2002's model, whose sensory weights are
  // constrained to sum to 1), less leaves part of vision's weight unassigned.
  double eyes_closed_weight_theta = 1.0;  // dimensionless, in (0, 1]
  double eyes_closed_weight_omega = 1.0;  // dimensionless, in (0, 1]
  // Standing on foam: the non-visual channel's noise is that of its own and the foam's, added in
  // variance (nonvisual_noise()); vision's weight in the fusion rises with it. The pad's
  // mechanical compliance is not modelled.
  bool on_foam = false;
  // and a rest-tremor torque.
  double tremor_amplitude = 0.0;     // amplitude A of the tremor torque A sin(2 pi f t + phi_0), N m (0 = off)
  double tremor_frequency = 5.0;     // its frequency f, Hz
  // Integration and episode, spec "Integration" and "Observation, reward, episode".
  double dt = 0.01;                 // RK4 step, s
  int max_steps = 1000;             // truncation after this many steps, steps
  double w_theta = 1.0;             // reward weight on theta^2, 1/rad^2
  double w_omega = 0.1;             // reward weight on omega^2, s^2/rad^2
  double w_tau = 0.0;               // reward weight on (tau_nc/tau_max)^2, dimensionless
  double w_rate = 0.0;              // reward weight on (a(t) - a(t-1))^2, the command's change per step, dimensionless
  bool observe_torque = false;      // append the previous applied torque tau(t-1), N m (not delayed), to the observation
  bool observe_efference = false;   // append the last d actions a(t-d) .. a(t-1) (efference copy)
  // Medio-lateral axis: a second inverted pendulum of the same body in the frontal
  // plane, decoupled from the first, with its own passive ankle/hip stiffness and damping, motor
  // noise, slow disturbance, torque limit and sensory noise (Winter 1995; Winter et al. 1998). It
  // shares the body (mass, length, inertia), the muscle filter, the sensory delay and its noise's
  // correlation time, the visual channel, dt, the episode and the reward weights. Off: the AP model.
  bool ml_axis = false;              // add the ML axis: 2 actions, [AP obs, ML obs], AP draws then ML draws
  AxisParams other_axes[kMaxAxes - 1];  // the axes after AP: [0] the ML axis's (fields ml_damping, ...)

  // One axis's own parameters: 0 the AP axis's (this object's base), 1 the ML axis's.
  AxisParams& axis(int a) { return a == 0 ? *this : other_axes[a - 1]; }
  const AxisParams& axis(int a) const { return a == 0 ? *this : other_axes[a - 1]; }

  // Moment of inertia actually used, kg m^2.
  double effective_inertia() const { return inertia > 0.0 ? inertia : mass * length * length; }
  // The filter factor actually used: lambda = 1 - exp(-dt/T_m) when T_m is given.
  double effective_filter_factor() const {
    return muscle_time_constant > 0.0 ? 1.0 - std::exp(-dt / muscle_time_constant) : filter_factor;
  }
  // SD of the noise on the seen lean and angular velocity: the non-visual channel's, fused with
  // the visual one when the eyes are open (see seen_noise()), rad and rad/s.
  double seen_noise_theta() const { return seen_noise(nonvisual_noise_theta(), visual_noise_theta); }
  double seen_noise_omega() const { return seen_noise(nonvisual_noise_omega(), visual_noise_omega); }
  // SD of the non-visual channel's noise: its own, and on foam the foam's independent noise,
  // sqrt(s^2 + s_foam^2), rad and rad/s.
  double nonvisual_noise_theta() const {
    return on_foam ? std::hypot(sensory_noise_theta, foam_noise_theta) : sensory_noise_theta;
  }
  double nonvisual_noise_omega() const {
    return on_foam ? std::hypot(sensory_noise_omega, foam_noise_omega) : sensory_noise_omega;
  }
  // Inverse-variance fusion of two unbiased estimates with noise SDs s and s_v: the fused SD is
  // (1/s^2 + 1/s_v^2)^(-1/2) = s s_v / sqrt(s^2 + s_v^2). No visual channel (s_v = 0, or the eyes
  // closed) leaves s.
  double seen_noise(double s, double s_visual) const {
    if (eyes_closed || s_visual == 0.0) return s;
    return s * s_visual / std::sqrt(s * s + s_visual * s_visual);
  }
  // Sensory delay d, steps.
  int delay_steps() const { return static_cast<int>(std::lround(sensory_delay / dt)); }
  // The visual channel's extra delay, steps: 0 without a visual channel or with the eyes closed.
  int visual_extra_delay_steps() const {
    const bool vision = !eyes_closed && (visual_noise_theta > 0.0 || visual_noise_omega > 0.0);
    return vision ? static_cast<int>(std::lround(visual_extra_delay / dt)) : 0;
  }
  // Observation length of one axis, and of the whole observation (observation_layout, below).
  int axis_observation_dim() const;
  int observation_dim() const;
  // The model's axes (axis.hpp): AP [, ML].
  int axes() const { return ml_axis ? 2 : 1; }
  // Actions per step: the AP torque [, the ML torque].
  int action_dim() const { return axes(); }
  // The ML axis as a one-axis model of its own: these parameters with the ML fields in place of
  // the AP ones (and no tremor: the rest tremor is an AP term).
  Params ml_params() const;
};

// ---- The observation's layout ----------------------------------------------------------

// One entry of the observation: what it holds, for which axis, and for an efference-copy
// entry how many steps back the action was taken.
struct ObservationEntry {
  enum Quantity {
    lean,              // seen theta, rad
    angular_velocity,  // seen omega, rad/s
    torque,            // applied torque tau(t-1), N m (observe_torque)
    action,            // efference copy a(t - lag), in [-1, 1] (observe_efference)
  };
  Quantity quantity;
  int axis;     // 0: AP, 1: ML
  int lag = 0;  // action entries: steps back, d .. 1; 0 otherwise

  // "theta", "omega", "tau(t-1)", "a(t-3)"; the ML axis's with _ml: "theta_ml", "a_ml(t-3)".
  std::string name() const {
    auto named = [this](const char* base) { return std::string(suffixed_name(base, axis).c_str()); };
    switch (quantity) {
      case lean: return named("theta");
      case angular_velocity: return named("omega");
      case torque: return named("tau") + "(t-1)";
      case action: return named("a") + "(t-" + std::to_string(lag) + ")";
    }
    return "";
  }
  // "theta", "omega", "tau" or "action".
  const char* quantity_name() const {
    static constexpr const char* names[] = {"theta", "omega", "tau", "action"};
    return names[quantity];
  }
};

// Calls f(ObservationEntry) for every entry of p's observation, in the order the model writes
// them (SensoryChannel::observe): per axis theta, omega [, tau(t-1)] [, a(t-d) .. a(t-1)], the
// ML axis's after the AP axis's. The one statement of the layout: the observation's length,
// the agent's input scales and Gymnasium's bounds all come from it.
template <class F>
void for_each_observation_entry(const Params& p, F&& f) {
  for (int axis = 0; axis < p.axes(); ++axis) {
    f(ObservationEntry{ObservationEntry::lean, axis});
    f(ObservationEntry{ObservationEntry::angular_velocity, axis});
    if (p.observe_torque) f(ObservationEntry{ObservationEntry::torque, axis});
    if (p.observe_efference) {
      for (int lag = p.delay_steps(); lag >= 1; --lag) f(ObservationEntry{ObservationEntry::action, axis, lag});
    }
  }
}

inline int Params::axis_observation_dim() const {
  int n = 0;
  for_each_observation_entry(*this, [&](const ObservationEntry& e) { n += e.axis == 0 ? 1 : 0; });
  return n;
}
inline int Params::observation_dim() const {
  int n = 0;
  for_each_observation_entry(*this, [&](const ObservationEntry&) { ++n; });
  return n;
}

// ---- Fields, their descriptions and ranges --------------------------------------------------

// A field's valid values: a closed or open interval, as validate() enforces it.
struct Range {
  double lo, hi;
  bool lo_open = false, hi_open = false;

  bool contains(double x) const {
    return std::isfinite(x) && (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  std::string text() const {
    auto num = [](double v) {
      if (std::isinf(v)) return std::string(v > 0 ? "inf" : "-inf");
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.10g", v);
      return std::string(buf);
    };
    return (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + (hi_open ? ")" : "]");
  }
};

namespace range {
inline constexpr double inf = INFINITY;
inline constexpr Range flag{0.0, 1.0};
}  // namespace range

// A field each axis has (AxisParams), with its description on the AP axis and its range on every
// axis: the one list of them, from which for_each_field takes the AP entries and every other axis's.
struct AxisField {
  const char* name;
  double AxisParams::*member;
  const char* doc;
  Range range;
};
inline constexpr AxisField kAxisFields[] = {
    {"damping", &AxisParams::damping, "passive ankle damping b, N m s/rad", Range{0.0, 1e4}},
    {"stiffness", &AxisParams::stiffness, "passive ankle stiffness k, N m/rad", Range{0.0, 1e5}},
    {"tau_max", &AxisParams::tau_max, "controller torque at action +-1, N m", Range{0.0, 1e4, true, false}},
    {"noise_amplitude", &AxisParams::noise_amplitude, "motor noise standard deviation c, N m", Range{0.0, 1000.0}},
    {"slow_disturbance", &AxisParams::slow_disturbance, "standard deviation c_slow of the slow disturbance torque, N m",
     Range{0.0, 1000.0}},
    {"slow_time_constant", &AxisParams::slow_time_constant, "correlation time T_slow of the slow disturbance, s",
     Range{0.0, 1e4, true, false}},
    // Sensory noise: 1 rad and 10 rad/s are already far beyond any sense of lean.
    {"sensory_noise_theta", &AxisParams::sensory_noise_theta, "standard deviation of the noise on the seen lean, rad",
     Range{0.0, 1.0}},
    {"sensory_noise_omega", &AxisParams::sensory_noise_omega,
     "standard deviation of the noise on the seen angular velocity, rad/s", Range{0.0, 10.0}},
    {"foam_noise_theta", &AxisParams::foam_noise_theta,
     "standard deviation of the foam's further noise on the non-visual lean (on_foam), rad", Range{0.0, 1.0}},
    {"foam_noise_omega", &AxisParams::foam_noise_omega,
     "standard deviation of the foam's further noise on the non-visual angular velocity (on_foam), rad/s",
     Range{0.0, 10.0}},
    {"theta_max", &AxisParams::theta_max, "termination lean |theta|, rad", Range{0.0, kPi / 2, true, false}},
    // Below theta_max (validate); 10 rad/s at the start would carry any body past the fall.
    {"theta0_max", &AxisParams::theta0_max, "reset draws theta_0 ~ U(-theta0_max, theta0_max), rad",
     Range{0.0, kPi / 2}},
    {"omega0_max", &AxisParams::omega0_max, "reset draws omega_0 ~ U(-omega0_max, omega0_max), rad/s",
     Range{0.0, 10.0}},
};
inline constexpr std::size_t kAxisFieldCount = std::size(kAxisFields);

// Another axis's value of a per-axis field: p.axis(axis).*member.
struct AxisMember {
  int axis;
  double AxisParams::*member;
  double& operator()(Params& p) const { return p.axis(axis).*member; }
  const double& operator()(const Params& p) const { return p.axis(axis).*member; }
};

// The field `member` of p (a member pointer or an AxisMember, as for_each_field gives it).
template <class P, class M>
decltype(auto) field(P& p, M member) {
  if constexpr (std::is_member_object_pointer_v<M>) {
    return (p.*member);
  } else {
    return member(p);
  }
}

inline constexpr auto kAxisFieldTexts = spell_per_axis(kAxisFields, NameRule::prefix, DocRule::label);

// Calls f(name, member, description with unit, valid range) for every field. The one list that
// JSON configs, validation, the Python bindings and Gymnasium keywords share. member is a
// pointer to a member of Params (or of its AP AxisParams), or for another axis's field an
// AxisMember: field(p, member) reaches either. The other axes' fields follow ml_axis, named and
// described by axis.hpp's rule from kAxisFields (ml_damping, ...).
template <class F>
void for_each_field(F&& f) {
  using namespace range;
  // The AP axis's entry of a per-axis field (kAxisFields), at its place in the list.
  auto ap = [&](double AxisParams::*member) {
    for (const AxisField& a : kAxisFields) {
      if (a.member == member) f(a.name, member, a.doc, a.range);
    }
  };
  // Each range holds every person (and the thesis's model) with room to spare, and stops values
  // that no body has before they reach the integrator: a child to a heavy adult, ankle
  // torques of a few hundred N m (m g l is about 700 N m), sway of a few degrees.
  f("mass", &Params::mass, "body mass above the ankle, kg", Range{0.0, 500.0, true, false});
  f("length", &Params::length, "ankle to centre of mass, m", Range{0.0, 3.0, true, false});
  f("gravity", &Params::gravity, "gravitational acceleration, m/s^2", Range{0.0, 30.0, true, false});
  f("inertia", &Params::inertia, "moment of inertia about the ankle, kg m^2; 0 = point mass m*l^2", Range{0.0, 5000.0});
  ap(&AxisParams::damping);
  ap(&AxisParams::stiffness);
  ap(&AxisParams::tau_max);
  ap(&AxisParams::noise_amplitude);
  f("filter_factor", &Params::filter_factor, "first-order torque filter factor lambda, dimensionless",
    Range{0.0, 1.0, true, false});
  f("muscle_time_constant", &Params::muscle_time_constant,
    "muscle activation time constant T_m, s; > 0 sets lambda = 1 - exp(-dt/T_m), 0 = use filter_factor",
    Range{0.0, 10.0});
  f("muscle_order", &Params::muscle_order,
    "stages of the muscle filter: 1 = first order; 2 = critically damped twitch, impulse response "
    "t/T_m^2 exp(-t/T_m) peaking at T_m (the contraction time), stages", Range{1.0, 2.0});
  ap(&AxisParams::slow_disturbance);
  ap(&AxisParams::slow_time_constant);
  f("sensory_delay", &Params::sensory_delay, "sensory delay; the controller sees the state of d = round(delay/dt) "
    "steps ago, s", Range{0.0, 2.0});
  ap(&AxisParams::sensory_noise_theta);
  ap(&AxisParams::sensory_noise_omega);
  ap(&AxisParams::foam_noise_theta);
  ap(&AxisParams::foam_noise_omega);
  f("sensory_noise_time_constant", &Params::sensory_noise_time_constant,
    "correlation time of the sensory noise (a first-order autoregression with the same SD), s; 0 = white",
    Range{0.0, 1e4});
  f("visual_noise_theta", &Params::visual_noise_theta,
    "standard deviation of the visual channel's lean estimate, fused with the other channel's, rad; 0 = no vision",
    Range{0.0, 1.0});
  f("visual_noise_omega", &Params::visual_noise_omega,
    "standard deviation of the visual channel's angular-velocity estimate, rad/s; 0 = no vision", Range{0.0, 10.0});
  f("visual_extra_delay", &Params::visual_extra_delay,
    "the visual channel's delay beyond sensory_delay: vision's estimate is of the state d + round(extra/dt) steps "
    "ago, s", Range{0.0, 1.0});
  f("eyes_closed", &Params::eyes_closed, "the visual channel is off (Romberg condition)", flag);
  f("eyes_closed_weight_theta", &Params::eyes_closed_weight_theta,
    "weight of the seen lean with the eyes closed (1 = vision's weight fully reassigned), dimensionless",
    Range{0.0, 1.0, true, false});
  f("eyes_closed_weight_omega", &Params::eyes_closed_weight_omega,
    "weight of the seen angular velocity with the eyes closed (1 = vision's weight fully reassigned), dimensionless",
    Range{0.0, 1.0, true, false});
  f("on_foam", &Params::on_foam,
    "standing on foam: the non-visual channel's noise adds the foam's (foam_noise_*) in variance", flag);
  f("tremor_amplitude", &Params::tremor_amplitude, "amplitude A of the rest-tremor torque A sin(2 pi f t + phi_0), N m",
    Range{0.0, 1000.0});
  f("tremor_frequency", &Params::tremor_frequency, "frequency f of the rest-tremor torque, Hz", Range{0.0, 50.0, true, false});
  // RK4 resolves the body's time scales (about 0.5 s) and the muscle's (tens of ms) below 0.1 s.
  f("dt", &Params::dt, "RK4 integration step, s", Range{0.0, 0.1, true, false});
  ap(&AxisParams::theta_max);
  f("max_steps", &Params::max_steps, "truncation after this many steps, steps", Range{1.0, 2147483647.0});
  f("w_theta", &Params::w_theta, "reward weight on theta^2, 1/rad^2", Range{0.0, 1e4});
  f("w_omega", &Params::w_omega, "reward weight on omega^2, s^2/rad^2", Range{0.0, 1e4});
  f("w_tau", &Params::w_tau, "reward weight on (tau_nc/tau_max)^2, dimensionless", Range{0.0, 1e4});
  f("w_rate", &Params::w_rate,
    "reward weight on (a(t) - a(t-1))^2, the change of the clipped command over a step (a(-1) = 0), dimensionless",
    Range{0.0, 1e6});
  ap(&AxisParams::theta0_max);
  ap(&AxisParams::omega0_max);
  f("observe_torque", &Params::observe_torque,
    "append the previous applied torque tau(t-1), N m, to the observation (the muscle's own state: not delayed)",
    flag);
  f("observe_efference", &Params::observe_efference,
    "append the last d actions a(t-d) .. a(t-1), dimensionless, to the observation (efference copy)", flag);
  f("ml_axis", &Params::ml_axis,
    "add the medio-lateral axis (a second, decoupled pendulum): 2 actions, observation [AP, ML]", flag);
  for (int axis = 1; axis < kMaxAxes; ++axis) {
    for (std::size_t i = 0; i < kAxisFieldCount; ++i) {
      const SpelledText& text = kAxisFieldTexts[i][axis];
      f(text.name.c_str(), AxisMember{axis, kAxisFields[i].member}, text.doc.c_str(), kAxisFields[i].range);
    }
  }
}

inline Params Params::ml_params() const {
  Params q = *this;
  q.ml_axis = false;
  static_cast<AxisParams&>(q) = axis(1);
  q.tremor_amplitude = 0.0;
  return q;
}

// An invalid parameter value; field() names it.
class ParamError : public std::invalid_argument {
 public:
  ParamError(const std::string& field, const std::string& message)
      : std::invalid_argument(message), field_(field) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

namespace detail {
inline std::string value_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
[[noreturn]] inline void reject(const char* field, double value, const std::string& rule) {
  throw ParamError(field, std::string("invalid parameter '") + field + "' = " + value_text(value) + ": must be " + rule);
}
}  // namespace detail

// The largest sensory delay, steps: the delay line is held in the state.
inline constexpr int kMaxDelaySteps = 1000;

// Throws ParamError naming the first offending field: the table's ranges, then the rules
// that relate two fields.
inline void validate(const Params& p) {
  for_each_field([&](const char* name, auto member, const char* /*doc*/, const Range& r) {
    const double v = static_cast<double>(field(p, member));
    if (!r.contains(v)) detail::reject(name, v, "in " + r.text());
  });
  for (int axis = 0; axis < kMaxAxes; ++axis) {
    const AxisParams& a = p.axis(axis);
    if (a.theta0_max >= a.theta_max) {
      detail::reject(prefixed_name("theta0_max", axis).c_str(), a.theta0_max,
                     std::string("below ") + prefixed_name("theta_max", axis).c_str() + " (rad)");
    }
  }
  if (p.tremor_amplitude > 0.0 && p.tremor_frequency * p.dt >= 0.5) {
    detail::reject("tremor_frequency", p.tremor_frequency, "below the Nyquist frequency 1/(2 dt) (Hz)");
  }
  if (p.delay_steps() > kMaxDelaySteps) {
    detail::reject("sensory_delay", p.sensory_delay,
                   "at most " + std::to_string(kMaxDelaySteps) + " steps of dt (s)");
  }
  if (p.delay_steps() + p.visual_extra_delay_steps() > kMaxDelaySteps) {
    detail::reject("visual_extra_delay", p.visual_extra_delay,
                   "at most " + std::to_string(kMaxDelaySteps) + " steps of dt with sensory_delay (s)");
  }
}

}  // namespace pendulum
