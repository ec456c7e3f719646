// Validation: every field against its Rule (schema.hpp; the model's through
// pendulum::validate), then the rules that relate fields.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "config/config.hpp"
#include "config/suggest.hpp"

namespace trainer {
namespace {

[[noreturn]] void reject(const std::string& key, const std::string& value, const std::string& rule) {
  throw ConfigError("config: '" + key + "' = " + value + ": must be " + rule);
}

void require(bool ok, const std::string& key, const std::string& rule) {
  if (!ok) throw ConfigError("config: '" + key + "' must be " + rule);
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string words_text(const std::vector<std::string_view>& words) {
  std::string s;
  for (std::size_t i = 0; i < words.size(); ++i) {
    s += (i == 0 ? "" : i + 1 == words.size() ? " or " : ", ") + std::string(words[i]);
  }
  return s;
}

// One field's value against its rule.
struct Checker {
  std::string key;
  const Rule& rule;

  template <class T>
    requires std::is_arithmetic_v<T>
  void operator()(T v) const {
    if constexpr (!std::is_same_v<T, bool>) {
      if (!rule.range.contains(static_cast<double>(v))) reject(key, number_text(v), "in " + rule.range.text());
    }
  }
  void operator()(const std::string& v) const {
    if (rule.words.empty() && v.empty()) reject(key, "\"\"", "a non-empty text");
    if (!rule.words.empty() && std::find(rule.words.begin(), rule.words.end(), v) == rule.words.end()) {
      reject(key, "\"" + v + "\"", words_text(rule.words));
    }
  }
  template <class T>
  void operator()(const std::vector<T>& v) const {
    if (v.size() < rule.min_items) {
      const std::size_t n = rule.min_items;
      require(false, key, "an array of at least " + std::to_string(n) + (n == 1 ? " entry" : " entries"));
    }
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      for (const T x : v) {
        if (!rule.range.contains(static_cast<double>(x))) {
          std::string all;
          for (const T y : v) all += (all.empty() ? "" : ", ") + number_text(y);
          reject(key, "[" + all + "]", "an array of entries in " + rule.range.text());
        }
      }
    }
  }
};

}  // namespace

void validate(const Config& c) {
  try {
    pendulum::validate(c.env);
  } catch (const pendulum::ParamError& e) {
    std::string msg = e.what();  // "invalid parameter 'mass' = ...": qualify the key
    const std::string quoted = "'" + e.field() + "'";
    const auto q = msg.find(quoted);
    throw ConfigError("config: " + (q == std::string::npos ? msg : msg.replace(q, quoted.size(), "'env." + e.field() + "'")));
  }
  for_each_section(c, [&](const std::string& section, const auto& s, auto fields) {
    if (section == "env") return;  // pendulum::validate, above
    fields([&](const char* name, auto member, const char*, const Rule& rule) {
      Checker{section + "." + name, rule}(pendulum::field(s, member));
    });
  });
  // The rules that relate fields.
  const AgentConfig& a = c.agent;
  require(a.buffer_size >= a.batch_size, "agent.buffer_size", ">= agent.batch_size");
  const TrainConfig& t = c.train;
  const std::size_t gain_size = static_cast<std::size_t>(c.env.action_dim()) * c.env.observation_dim();
  require(t.init_gain.empty() || t.init_policy == "best_static", "train.init_gain",
          "empty unless train.init_policy is best_static");
  require(t.init_gain.empty() || t.init_gain.size() == gain_size, "train.init_gain",
          "empty or " + std::to_string(gain_size) + " entries (actions x observation entries), got " +
              std::to_string(t.init_gain.size()));
  make_context(c);
}

void validate_for_training(const Config& c) {
  require(c.train.init_policy != "best_static" || !c.train.init_gain.empty(), "train.init_gain",
          "given with train.init_policy best_static: python -m pendulum_core train computes it (the linearised "
          "model's best static linear policy)");
}

pendulum::Context make_context(const Config& c) {
  const ContextConfig& x = c.context;
  const std::size_t n = x.fields.size();
  const auto count = [](std::size_t k) { return std::to_string(k) + (k == 1 ? " entry" : " entries"); };
  require(x.low.size() == n, "context.low", "one value per context.fields entry (" + count(n) + "), got " +
          count(x.low.size()));
  require(x.high.size() == n, "context.high", "one value per context.fields entry (" + count(n) + "), got " +
          count(x.high.size()));
  require(x.log.empty() || x.log.size() == n, "context.log", "empty (all linear) or one flag per context.fields "
          "entry (" + count(n) + "), got " + count(x.log.size()));
  std::vector<pendulum::ContextField> fields;
  for (std::size_t i = 0; i < n; ++i) fields.push_back({x.fields[i], x.low[i], x.high[i], !x.log.empty() && x.log[i]});
  try {
    pendulum::Context context(fields, c.env);
    context.check_inside(c.env, "the evaluation runs at env's values, but");
    return context;
  } catch (const pendulum::ContextError& e) {
    const std::string what = e.what();
    if (what.rfind("the evaluation", 0) == 0) {
      throw ConfigError("config: 'env." + x.fields[e.index()] + "': " + what);
    }
    std::string hint;  // for an unknown context field: the nearest model field's name
    if (e.key() == "fields") {
      std::vector<std::string> names;
      pendulum::for_each_field([&](const char* name, auto...) { names.emplace_back(name); });
      if (std::find(names.begin(), names.end(), x.fields[e.index()]) == names.end()) {
        hint = suggestion(x.fields[e.index()], names);
      }
    }
    throw ConfigError("config: 'context." + e.key() + "[" + std::to_string(e.index()) + "]' (" + x.fields[e.index()] +
                      "): " + what + hint);
  }
}

}  // namespace trainer
