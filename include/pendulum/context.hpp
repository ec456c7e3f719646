// Domain randomisation with context: a list of model fields whose values are drawn at every
// episode reset from [low, high] (uniform, or uniform in log), and shown to the policy as
// inputs normalised to [-1, 1] after its observation. A context policy trained over these
// ranges is then simulated at any values inside them (ContextPolicy, policy.hpp), so that a
// fit's candidate is a simulation and not a training.
#pragma once

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "pendulum/model/params.hpp"
#include "pendulum/rng.hpp"

namespace pendulum {

struct ContextField {
  std::string name;   // a model field (for_each_field), of type double
  double low = 0.0;   // lowest value drawn, in the field's unit
  double high = 0.0;  // highest value drawn, in the field's unit
  bool log = false;   // drawn uniformly in log(value), normalised on the log scale (low > 0)
};

// A context problem; field() names the offending entry's index and what is wrong.
class ContextError : public std::invalid_argument {
 public:
  ContextError(int index, std::string key, const std::string& message)
      : std::invalid_argument(message), index_(index), key_(std::move(key)) {}
  int index() const { return index_; }           // position in the context list
  const std::string& key() const { return key_; }  // "fields", "low", "high" or "log"

 private:
  int index_;
  std::string key_;
};

class Context {
 public:
  Context() = default;
  // Validated against `base`: every name a double model field, at most once; low < high,
  // both inside the field's range (low > 0 on a log scale); not sensory_delay where the
  // observation carries the efference copy (its length would change).
  Context(std::vector<ContextField> fields, const Params& base) : fields_(std::move(fields)) {
    for (int i = 0; i < size(); ++i) check(i, base);
  }

  int size() const { return static_cast<int>(fields_.size()); }
  bool empty() const { return fields_.empty(); }
  const std::vector<ContextField>& fields() const { return fields_; }

  // Draws size() values from rng, in order: one uniform draw per field.
  void sample(Rng& rng, double* values) const {
    for (int i = 0; i < size(); ++i) {
      const ContextField& f = fields_[i];
      const double u = rng.uniform();
      values[i] = f.log ? std::exp(std::log(f.low) + u * (std::log(f.high) - std::log(f.low)))
                        : f.low + u * (f.high - f.low);
    }
  }
  // The network inputs: 2 (v - low) / (high - low) - 1 (of the logs on a log scale), so
  // [low, high] maps to [-1, 1].
  void normalise(const double* values, double* out) const {
    for (int i = 0; i < size(); ++i) {
      const ContextField& f = fields_[i];
      out[i] = f.log ? 2.0 * (std::log(values[i]) - std::log(f.low)) / (std::log(f.high) - std::log(f.low)) - 1.0
                     : 2.0 * (values[i] - f.low) / (f.high - f.low) - 1.0;
    }
  }
  // The context fields' values in p.
  std::vector<double> values(const Params& p) const {
    std::vector<double> v;
    for (const auto& f : fields_) v.push_back(*member(f.name, p));
    return v;
  }
  std::vector<double> inputs(const Params& p) const {
    std::vector<double> v = values(p), out(v.size());
    normalise(v.data(), out.data());
    return out;
  }
  // base with the context fields set to values (validated).
  Params apply(const Params& base, const double* values) const {
    Params p = base;
    for (int i = 0; i < size(); ++i) *member(fields_[i].name, p) = values[i];
    validate(p);
    return p;
  }
  // Throws ContextError naming the first field whose value in p lies outside its range.
  void check_inside(const Params& p, const std::string& what) const {
    for (int i = 0; i < size(); ++i) {
      const ContextField& f = fields_[i];
      const double v = *member(f.name, p);
      if (!(v >= f.low && v <= f.high)) {
        throw ContextError(i, "fields", what + " '" + f.name + "' = " + detail::value_text(v) +
                                            " lies outside the context range [" + detail::value_text(f.low) + ", " +
                                            detail::value_text(f.high) + "]");
      }
    }
  }

  // The double member of p named `name`, or null (an unknown name, or an int or bool field).
  static double* member(const std::string& name, Params& p) {
    double* out = nullptr;
    for_each_field([&](const char* n, auto m, const char*, const Range&) {
      if constexpr (std::is_same_v<std::remove_reference_t<decltype(field(p, m))>, double>) {
        if (name == n) out = &field(p, m);
      }
    });
    return out;
  }
  static const double* member(const std::string& name, const Params& p) {
    return member(name, const_cast<Params&>(p));
  }

 private:
  void check(int i, const Params& base) const {
    const ContextField& f = fields_[i];
    bool known = false;
    Range range{0, 0};
    for_each_field([&](const char* n, auto, const char*, const Range& r) {
      if (f.name == n) known = true, range = r;
    });
    const std::string q = "'" + f.name + "'";
    if (!known) throw ContextError(i, "fields", q + " is not a model field");
    if (!member(f.name, base)) throw ContextError(i, "fields", q + " is not a real-valued model field");
    for (int j = 0; j < i; ++j)
      if (fields_[j].name == f.name) throw ContextError(i, "fields", q + " is given twice");
    if (f.name == "sensory_delay" && base.observe_efference) {
      throw ContextError(i, "fields", q + " cannot be a context field while observe_efference is on: "
                                          "the efference copy's length would change with it");
    }
    if (f.name == "dt") throw ContextError(i, "fields", q + " cannot be a context field: the step is fixed");
    if (!range.contains(f.low)) {
      throw ContextError(i, "low", detail::value_text(f.low) + " is outside " + q + "'s range " + range.text());
    }
    if (!range.contains(f.high)) {
      throw ContextError(i, "high", detail::value_text(f.high) + " is outside " + q + "'s range " + range.text());
    }
    if (!(f.low < f.high)) {
      throw ContextError(i, "high", detail::value_text(f.high) + " must be above low (" + detail::value_text(f.low) +
                                        ")");
    }
    if (f.log && !(f.low > 0)) {
      throw ContextError(i, "low", detail::value_text(f.low) + " must be > 0 on a log scale");
    }
  }

  std::vector<ContextField> fields_;
};

}  // namespace pendulum
