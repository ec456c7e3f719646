#include "config/config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "config/presets.hpp"
#include "config/suggest.hpp"

namespace trainer {
namespace {

using nlohmann::json;
using nlohmann::ordered_json;

std::string type_name(const json& v) { return v.type_name(); }

// Reads one JSON value into a field, with a type check that names the key.
struct Reader {
  std::string source;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw ConfigError("config " + source + ": '" + key + "' " + what);
  }
  void read(const json& v, double& out, const std::string& key) const {
    if (!v.is_number()) fail(key, "must be a number, got " + type_name(v) + " " + v.dump());
    out = v.get<double>();
  }
  void read(const json& v, int& out, const std::string& key) const {
    std::int64_t x;
    read(v, x, key);
    if (x < INT32_MIN || x > INT32_MAX) fail(key, "is out of the integer range");
    out = static_cast<int>(x);
  }
  void read(const json& v, std::int64_t& out, const std::string& key) const {
    if (v.is_number_integer()) {
      out = v.get<std::int64_t>();
    } else if (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>() &&
               std::abs(v.get<double>()) < 9e15) {
      out = static_cast<std::int64_t>(v.get<double>());  // 1e5 written as a float
    } else {
      fail(key, "must be an integer, got " + type_name(v) + " " + v.dump());
    }
  }
  void read(const json& v, bool& out, const std::string& key) const {
    if (!v.is_boolean()) fail(key, "must be true or false, got " + type_name(v) + " " + v.dump());
    out = v.get<bool>();
  }
  void read(const json& v, std::string& out, const std::string& key) const {
    if (!v.is_string()) fail(key, "must be a string, got " + type_name(v) + " " + v.dump());
    out = v.get<std::string>();
  }
  template <class T>
  void read(const json& v, std::vector<T>& out, const std::string& key) const {
    if (!v.is_array()) fail(key, "must be an array, got " + type_name(v) + " " + v.dump());
    out.clear();
    for (std::size_t i = 0; i < v.size(); ++i) {
      T x;
      read(v[i], x, key + "[" + std::to_string(i) + "]");
      out.push_back(x);
    }
  }
};

// Reads the keys of j that the section's field list names into s; any other key is an error
// that suggests the nearest field.
template <class Struct, class Fields>
void read_section(const json& j, const std::string& section, Struct& s, Fields&& fields, const Reader& reader) {
  if (!j.is_object()) reader.fail(section, "must be an object, got " + type_name(j));
  std::vector<std::string> known;
  fields([&](const char* name, auto...) { known.push_back(section + "." + name); });
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string key = section + "." + it.key();
    if (std::find(known.begin(), known.end(), key) == known.end()) {
      throw ConfigError("config " + reader.source + ": unknown key '" + key + "'" + suggestion(key, known));
    }
  }
  fields([&](const char* name, auto member, auto&&...) {
    if (j.contains(name)) reader.read(j.at(name), pendulum::field(s, member), section + "." + name);
  });
}

// Reads every section that `layer` has into c.
void read_layer(const json& layer, Config& c, const Reader& reader) {
  for_each_section(c, [&](const char* section, auto& s, auto fields) {
    if (layer.contains(section)) read_section(layer.at(section), section, s, fields, reader);
  });
}

json parse_json(const std::string& text, const std::string& source) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw ConfigError("config " + source + ": not valid JSON (" + std::string(e.what()) + ")");
  }
}

// Writes each SECTION.KEY=VALUE into j. VALUE is read as JSON (0.1, true, [64, 64], "x"),
// and as a plain string when it is not JSON (td3). Keys are checked later, with the file's.
void apply_overrides(json& j, const std::vector<std::string>& overrides) {
  if (!j.is_object()) return;  // parse_config reports it
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    const std::string key = o.substr(0, eq);
    const auto dot = key.find('.');
    if (eq == std::string::npos || dot == std::string::npos || dot == 0 || dot + 1 == key.size() ||
        key.find('.', dot + 1) != std::string::npos) {
      throw ConfigError("--set '" + o + "': expected SECTION.KEY=VALUE, for example env.filter_factor=0.1");
    }
    const std::string text = o.substr(eq + 1);
    json value = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (value.is_discarded()) value = text;
    const std::string section = key.substr(0, dot), name = key.substr(dot + 1);
    if (!j.contains(section)) j[section] = json::object();
    if (!j[section].is_object()) throw ConfigError("--set '" + o + "': section '" + section + "' is not an object");
    j[section][name] = value;
  }
}

std::string describe(const std::string& source, const std::vector<std::string>& overrides) {
  std::string s = source;
  for (const auto& o : overrides) s += " --set " + o;
  return s;
}

// The top level holds the sections and, optionally, the name of a recipe.
void check_top_level(const json& j, const Reader& reader) {
  if (!j.is_object()) throw ConfigError("config " + reader.source + ": the top level must be an object");
  std::vector<std::string> known;
  Config blank;
  for_each_section(blank, [&](const char* section, auto&&...) { known.emplace_back(section); });
  std::string list;
  for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
  known.emplace_back("recipe");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(known.begin(), known.end(), it.key()) == known.end()) {
      throw ConfigError("config " + reader.source + ": unknown section '" + it.key() + "'" +
                        suggestion(it.key(), known) + " (sections: " + list + "; and \"recipe\": NAME)");
    }
  }
}

// A name given as a string at `key`, or "" where there is none.
std::string name_at(const json& j, const std::string& key, const Reader& reader) {
  if (!j.contains(key)) return "";
  if (!j.at(key).is_string()) reader.fail(key == "preset" ? "env.preset" : key, "must be a name, got " + j.at(key).dump());
  return j.at(key).get<std::string>();
}

}  // namespace

Config parse_config(const std::string& text, const std::string& source, const std::vector<std::string>& overrides) {
  json j = parse_json(text, source);
  apply_overrides(j, overrides);
  const Reader reader{describe(source, overrides)};
  check_top_level(j, reader);
  Config c;
  if (j.contains("env") && j["env"].is_object()) {
    const std::string preset = name_at(j["env"], "preset", reader);
    if (!preset.empty()) {
      const NamedPart part = load_preset(preset, source);
      read_layer(part.sections, c, Reader{"preset " + part.path});
      j["env"].erase("preset");
    }
  }
  const std::string recipe = name_at(j, "recipe", reader);
  if (!recipe.empty()) {
    const NamedPart part = load_recipe(recipe, source);
    read_layer(part.sections, c, Reader{"recipe " + part.path});
    j.erase("recipe");
  }
  read_layer(j, c, reader);
  try {
    validate(c);
  } catch (const ConfigError& e) {
    std::string msg = e.what();
    if (msg.rfind("config: ", 0) == 0) msg = "config " + reader.source + ": " + msg.substr(8);
    throw ConfigError(msg);
  }
  return c;
}

Config load_config(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path);
  if (!in) throw ConfigError("config file '" + path + "' cannot be read (missing or not readable)");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path, overrides);
}

std::string config_to_json(const Config& c) {
  ordered_json j;
  for_each_section(c, [&](const char* section, const auto& s, auto fields) {
    ordered_json out = ordered_json::object();
    fields([&](const char* name, auto member, auto&&...) { out[name] = pendulum::field(s, member); });
    j[section] = out;
  });
  return j.dump(2) + "\n";
}

}  // namespace trainer
