// Trainer config: defaults, JSON mirror, and errors that name the key.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "config/config.hpp"
#include "config/presets.hpp"

using namespace trainer;

namespace {
std::string error_of(const std::string& json) {
  try {
    parse_config(json, "cfg.json");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// A shipped preset's file read as plain JSON, apart from the config reader: the gains it must
// hand on, whatever its fit last set them to.
nlohmann::json shipped_preset(const std::string& name) {
  for (const std::string& dir : preset_dirs()) {
    std::ifstream in(std::filesystem::path(dir) / (name + ".json"));
    if (in) return nlohmann::json::parse(in);
  }
  FAIL("no preset file " << name << ".json");
  return {};
}
}  // namespace

TEST_CASE("an empty config is the defaults, and the dump parses back to itself", "[config]") {
  const Config c = parse_config("{}", "cfg.json");
  CHECK(c.env.filter_factor == 0.83);
  CHECK(c.agent.batch_size == 256);
  const std::string dumped = config_to_json(c);
  CHECK(config_to_json(parse_config(dumped, "dump")) == dumped);
  CHECK(dumped.find("\"termination_penalty\"") != std::string::npos);
  CHECK(dumped.find("\"observe_torque\"") != std::string::npos);
}

TEST_CASE("values override the defaults", "[config]") {
  const Config c = parse_config(R"({"env": {"filter_factor": 0.35, "max_steps": 500},
                                    "agent": {"actor_hidden": [32, 16], "algorithm": "ddpg"},
                                    "train": {"total_steps": 1e4}, "output": {"run_dir": "x"}})",
                                "cfg.json");
  CHECK(c.env.filter_factor == 0.35);
  CHECK(c.env.max_steps == 500);
  CHECK(c.agent.actor_hidden == std::vector<int>{32, 16});
  CHECK(c.agent.algorithm == "ddpg");
  CHECK(c.train.total_steps == 10000);
  CHECK(c.output.run_dir == "x");
}

TEST_CASE("config errors name the key and suggest near misses", "[config]") {
  CHECK_THAT(error_of(R"({"agent": {"actor_lrr": 1e-3}})"),
             Catch::Contains("unknown key 'agent.actor_lrr'") && Catch::Contains("did you mean 'agent.actor_lr'"));
  CHECK_THAT(error_of(R"({"env": {"filter_facter": 0.5}})"), Catch::Contains("'env.filter_factor'"));
  CHECK_THAT(error_of(R"({"agnet": {}})"), Catch::Contains("unknown section 'agnet'") && Catch::Contains("'agent'"));
  CHECK_THAT(error_of(R"({"train": {"total_steps": "many"}})"),
             Catch::Contains("'train.total_steps' must be an integer"));
  CHECK_THAT(error_of(R"({"train": {"total_steps": 1.5}})"), Catch::Contains("'train.total_steps'"));
  CHECK_THAT(error_of(R"({"agent": {"prioritized": 1}})"), Catch::Contains("'agent.prioritized' must be true or false"));
  CHECK_THAT(error_of(R"({"agent": {"gamma": 1.0}})"), Catch::Contains("'agent.gamma' = 1: must be in [0, 1)"));
  CHECK_THAT(error_of(R"({"agent": {"algorithm": "sac"}})"), Catch::Contains("'agent.algorithm'"));
  CHECK_THAT(error_of(R"({"agent": {"actor_hidden": [64, 0]}})"), Catch::Contains("'agent.actor_hidden'"));
  CHECK_THAT(error_of(R"({"env": {"mass": -1}})"), Catch::Contains("'env.mass'"));
  CHECK_THAT(error_of(R"({"env": {"filter_factor": 0}})"), Catch::Contains("'env.filter_factor'"));
  CHECK_THAT(error_of(R"({"env": {"dt": 0}})"), Catch::Contains("'env.dt'"));
  CHECK_THAT(error_of("{not json"), Catch::Contains("cfg.json") && Catch::Contains("not valid JSON"));
  CHECK_THAT(error_of("[1, 2]"), Catch::Contains("top level"));
  CHECK_THROWS_WITH(load_config("/nonexistent/cfg.json"), Catch::Contains("/nonexistent/cfg.json"));
}

TEST_CASE("env presets are a named base that the config's own values override", "[config]") {
  const Config c = parse_config(R"({"env": {"preset": "delayed", "sensory_delay": 0.1}})", "cfg.json");
  CHECK(c.env.muscle_time_constant == 0.1);  // from configs/presets/delayed.json
  CHECK(c.env.slow_disturbance == 0.3);
  CHECK(c.env.sensory_delay == 0.1);  // the config's own value wins
  const Config thesis = parse_config(R"({"env": {"preset": "thesis"}})", "cfg.json");
  CHECK(config_to_json(thesis) == config_to_json(parse_config("{}", "cfg.json")));
  CHECK_THAT(error_of(R"({"env": {"preset": "delaied"}})"),
             Catch::Contains("unknown preset") && Catch::Contains("did you mean 'delayed'"));
  CHECK_THAT(error_of(R"({"env": {"preset": 3}})"), Catch::Contains("'env.preset'"));
  CHECK_THAT(error_of(R"({"env": {"preset": "delayed", "sensory_delay": -1}})"),
             Catch::Contains("'env.sensory_delay'"));
}

TEST_CASE("the classical reference's gains are part of the train section", "[config]") {
  const Config c = parse_config(R"({"train": {"reference_kp": 1.4, "reference_kd": 0.65, "reference_ki": 0.1}})",
                                "cfg.json");
  CHECK(c.train.reference[0].kp == 1.4);
  CHECK(c.train.reference[0].ki == 0.1);
  CHECK(parse_config("{}", "cfg.json").train.reference[0].kp == 1.3);
}

namespace {
std::string override_error(const std::vector<std::string>& sets) {
  try {
    parse_config(R"({"env": {"filter_factor": 0.35}})", "cfg.json", sets);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("set overrides (train --set) come after the file and are validated like it", "[config]") {
  const Config c = parse_config(R"({"env": {"filter_factor": 0.35}, "agent": {"algorithm": "ddpg"}})", "cfg.json",
                                {"env.filter_factor=0.1", "agent.algorithm=td3", "agent.actor_hidden=[32, 16]",
                                 "train.total_steps=1e4", "env.observe_torque=true", "output.run_dir=\"runs/x\""});
  CHECK(c.env.filter_factor == 0.1);
  CHECK(c.agent.algorithm == "td3");  // a bare string
  CHECK(c.agent.actor_hidden == std::vector<int>{32, 16});
  CHECK(c.train.total_steps == 10000);
  CHECK(c.env.observe_torque);
  CHECK(c.output.run_dir == "runs/x");
  // The last of two settings of one key wins; a preset given by --set is a base like the file's.
  CHECK(parse_config("{}", "d", {"env.max_steps=10", "env.max_steps=20"}).env.max_steps == 20);
  CHECK(parse_config("{}", "d", {"env.preset=delayed"}).env.sensory_delay == 0.15);

  CHECK_THAT(override_error({"env.filter_factr=0.1"}),
             Catch::Contains("cfg.json --set env.filter_factr=0.1: unknown key 'env.filter_factr'") &&
                 Catch::Contains("did you mean 'env.filter_factor'"));
  CHECK_THAT(override_error({"env.filter_factor=2"}), Catch::Contains("'env.filter_factor' = 2"));
  CHECK_THAT(override_error({"agent.batch_size=abc"}), Catch::Contains("'agent.batch_size' must be an integer"));
  CHECK_THAT(override_error({"nosuch.key=1"}), Catch::Contains("unknown section 'nosuch'"));
  for (const std::string bad : {"filter_factor=0.1", "env.filter_factor", ".x=1", "env.=1", "env.a.b=1"}) {
    CHECK_THAT(override_error({bad}), Catch::Contains("expected SECTION.KEY=VALUE"));
  }
}

TEST_CASE("the context section: empty by default, parsed, dumped, and its errors name the key", "[config][context]") {
  const Config empty = parse_config("{}", "cfg.json");
  CHECK(empty.context.fields.empty());
  CHECK(make_context(empty).empty());
  CHECK(config_to_json(empty).find("\"context\": {\n    \"fields\": [],") != std::string::npos);

  const std::string ok = R"({"env": {"stiffness": 8.0, "noise_amplitude": 1.0},
      "context": {"fields": ["stiffness", "noise_amplitude"], "low": [4, 0.1], "high": [12, 10], "log": [false, true]}})";
  const Config c = parse_config(ok, "cfg.json");
  CHECK(c.context.fields == std::vector<std::string>{"stiffness", "noise_amplitude"});
  CHECK(c.context.log == std::vector<bool>{false, true});
  const pendulum::Context context = make_context(c);
  REQUIRE(context.size() == 2);
  CHECK(context.fields()[1].log);
  const std::string dumped = config_to_json(c);
  CHECK(config_to_json(parse_config(dumped, "dump")) == dumped);
  // log may be left out: every field linear
  CHECK_FALSE(make_context(parse_config(R"({"context": {"fields": ["damping"], "low": [0.5], "high": [2]}})", "c"))
                  .fields()[0].log);
  CHECK(parse_config(ok, "cfg.json", {"context.high=[20, 10]"}).context.high == std::vector<double>{20, 10});

  CHECK(error_of(R"({"context": {"field": ["damping"]}})") ==
        "config cfg.json: unknown key 'context.field'; did you mean 'context.fields'?");
  CHECK(error_of(R"({"context": {"fields": ["dampin"], "low": [0.5], "high": [2]}})") ==
        "config cfg.json: 'context.fields[0]' (dampin): 'dampin' is not a model field; did you mean 'damping'?");
  CHECK(error_of(R"({"context": {"fields": ["damping"], "low": [0.5, 1], "high": [2]}})") ==
        "config cfg.json: 'context.low' must be one value per context.fields entry (1 entry), got 2 entries");
  CHECK(error_of(R"({"context": {"fields": ["damping"], "low": [0.5], "high": [2], "log": [true, false]}})")
            .find("'context.log' must be empty (all linear) or one flag") != std::string::npos);
  CHECK(error_of(R"({"context": {"fields": ["damping"], "low": ["x"], "high": [2]}})") ==
        "config cfg.json: 'context.low[0]' must be a number, got string \"x\"");
  CHECK(error_of(R"({"context": {"fields": ["damping"], "low": [0], "high": [2], "log": [true]}})") ==
        "config cfg.json: 'context.low[0]' (damping): 0 must be > 0 on a log scale");
  CHECK(error_of(R"({"context": {"fields": ["max_steps"], "low": [10], "high": [20]}})")
            .find("'context.fields[0]' (max_steps): 'max_steps' is not a real-valued model field") != std::string::npos);
  CHECK(error_of(R"({"env": {"sensory_delay": 0.1, "observe_efference": true},
                     "context": {"fields": ["sensory_delay"], "low": [0.1], "high": [0.2]}})")
            .find("efference copy's length would change") != std::string::npos);
  // Evaluation runs at env's values: they must lie in the ranges.
  CHECK(error_of(R"({"env": {"damping": 5}, "context": {"fields": ["damping"], "low": [0.5], "high": [2]}})") ==
        "config cfg.json: 'env.damping': the evaluation runs at env's values, but 'damping' = 5 lies outside the "
        "context range [0.5, 2]");
}

TEST_CASE("a value outside its field's range fails on one line naming the key, the value and the range", "[config]") {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"env": {"omega0_max": 1e308}})", "config cfg.json: invalid parameter 'env.omega0_max' = 1e+308: must be in [0, 10]"},
      {R"({"agent": {"obs_scale_omega": 1e308}})", "config cfg.json: 'agent.obs_scale_omega' = 1e+308: must be in (0, 10000]"},
      {R"({"agent": {"actor_lr": 2}})", "config cfg.json: 'agent.actor_lr' = 2: must be in (0, 1]"},
      {R"({"agent": {"reward_scale": 1e30}})", "config cfg.json: 'agent.reward_scale' = 1e+30: must be in (0, 1000000]"},
      {R"({"agent": {"algorithm": "sac"}})", "config cfg.json: 'agent.algorithm' = \"sac\": must be ddpg or td3"},
      {R"({"agent": {"actor_hidden": [64, 0]}})",
       "config cfg.json: 'agent.actor_hidden' = [64, 0]: must be an array of entries in [1, 65536]"},
      {R"({"agent": {"critic_hidden": []}})", "config cfg.json: 'agent.critic_hidden' must be an array of at least 1 entry"},
      {R"({"train": {"reference_kp": -1}})", "config cfg.json: 'train.reference_kp' = -1: must be in [0, 20]"},
      {R"({"train": {"eval_seconds": 5}})", "config cfg.json: 'train.eval_seconds' = 5: must be in (5, 3600]"},
      {R"({"train": {"threads": 0}})", "config cfg.json: 'train.threads' = 0: must be in [1, 256]"},
      {R"({"env": {"dt": 0.5}})", "config cfg.json: invalid parameter 'env.dt' = 0.5: must be in (0, 0.1]"},
      {R"({"env": {"mass": 1000}})", "config cfg.json: invalid parameter 'env.mass' = 1000: must be in (0, 500]"},
      {R"({"output": {"run_dir": ""}})", "config cfg.json: 'output.run_dir' = \"\": must be a non-empty text"},
  };
  for (const auto& [json, message] : cases) {
    INFO(json);
    CHECK(error_of(json) == message);
  }
  // --set values are checked by the same rules.
  CHECK_THROWS_WITH(parse_config("{}", "cfg.json", {"agent.obs_scale_omega=1e308"}),
                    "config cfg.json --set agent.obs_scale_omega=1e308: 'agent.obs_scale_omega' = 1e+308: must be in "
                    "(0, 10000]");
}

TEST_CASE("every schema field is documented, named once, and its default lies within its rule", "[config]") {
  Config c;
  std::vector<std::string> names;
  for_each_section(c, [&](const std::string& section, auto&, auto fields) {
    fields([&](const char* name, auto, const char* doc, const Rule&) {
      CHECK(std::string(doc).size() > 5);
      names.push_back(section + "." + name);
    });
  });
  std::sort(names.begin(), names.end());
  CHECK(std::adjacent_find(names.begin(), names.end()) == names.end());
  CHECK(names.size() > 80);
  CHECK_NOTHROW(validate(c));
}

TEST_CASE("a preset carries the controller fitted with it, and the config's own gains win", "[config][preset]") {
  const nlohmann::json fitted = shipped_preset("young_adult")["controller"];
  const nlohmann::json fitted_2d = shipped_preset("young_adult_2d")["controller"];
  const Config young = parse_config(R"({"env": {"preset": "young_adult"}})", "cfg.json");
  CHECK(young.env.stiffness == shipped_preset("young_adult")["env"]["stiffness"].get<double>());
  CHECK(young.train.reference[0].kp == fitted["kp"].get<double>());
  CHECK(young.train.reference[0].kd == fitted["kd"].get<double>());
  CHECK(young.train.reference[0].ki == 0.0);
  const Config two = parse_config(R"({"env": {"preset": "young_adult_2d"}})", "cfg.json");
  CHECK(two.train.reference[1].kp == fitted_2d["kp_ml"].get<double>());
  CHECK(two.train.reference[1].kd == fitted_2d["kd_ml"].get<double>());
  CHECK(two.train.reference[1].kp != two.train.reference[0].kp);  // the ML gains are the ML axis's own
  const Config own = parse_config(R"({"env": {"preset": "young_adult"}, "train": {"reference_kp": 1.7}})", "cfg.json");
  CHECK(own.train.reference[0].kp == 1.7);
  CHECK(own.train.reference[0].kd == fitted["kd"].get<double>());  // the preset's, where the config sets none
  CHECK(parse_config(R"({"env": {"preset": "thesis"}})", "cfg.json").train.reference[0].kp == 1.3);
}

TEST_CASE("a recipe is a named base between the preset and the config's own sections", "[config][recipe]") {
  const Config c = parse_config(R"({"recipe": "td3_fitted", "env": {"preset": "young_adult"}})", "cfg.json");
  CHECK(c.agent.algorithm == "td3");
  CHECK(c.agent.smooth_temporal == 300.0);
  CHECK(c.env.w_omega == 0.045);
  CHECK(c.env.observe_efference);
  CHECK(c.env.stiffness == shipped_preset("young_adult")["env"]["stiffness"].get<double>());  // the preset's model
  CHECK(c.train.total_steps == 30000);
  CHECK(c.train.reference[0].kp == shipped_preset("young_adult")["controller"]["kp"].get<double>());  // its controller
  // The config's own values, then --set, win over the recipe's.
  const Config own = parse_config(R"({"recipe": "td3_fitted", "agent": {"tau": 0.01}, "env": {"w_omega": 0.2}})",
                                  "cfg.json", {"agent.smooth_spatial=1"});
  CHECK(own.agent.tau == 0.01);
  CHECK(own.env.w_omega == 0.2);
  CHECK(own.agent.smooth_spatial == 1.0);
  CHECK(own.agent.smooth_temporal == 300.0);
  // The dump stands alone: neither recipe nor preset, and it reads back to itself.
  const std::string dumped = config_to_json(c);
  CHECK(dumped.find("recipe") == std::string::npos);
  CHECK(dumped.find("preset") == std::string::npos);
  CHECK(config_to_json(parse_config(dumped, "dump")) == dumped);

  CHECK_THAT(error_of(R"({"recipe": "td3_fited"})"),
             Catch::Contains("unknown recipe 'recipe' = \"td3_fited\"; did you mean 'td3_fitted'?") &&
                 Catch::Contains("td3_delayed"));
  CHECK_THAT(error_of(R"({"recipe": 3})"), Catch::Contains("'recipe' must be a name"));
  CHECK_THAT(error_of(R"({"recipes": "td3_fitted"})"), Catch::Contains("unknown section 'recipes'; did you mean 'recipe'?"));
}

TEST_CASE("every shipped config, preset and recipe resolves and validates", "[config]") {
  namespace fs = std::filesystem;
  const fs::path root(PENDULUM_CONFIG_DIR);
  int configs = 0, presets = 0, recipes = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    const fs::path& p = entry.path();
    if (p.extension() != ".json") continue;
    const std::string folder = p.parent_path().filename().string();
    INFO(p.string());
    if (folder == "sweeps") continue;  // sweep files name a base config: not configs themselves
    if (folder == "presets") {
      CHECK_NOTHROW(parse_config(R"({"env": {"preset": ")" + p.stem().string() + "\"}}", "preset"));
      ++presets;
    } else if (folder == "recipes") {
      CHECK_NOTHROW(parse_config(R"({"recipe": ")" + p.stem().string() + "\"}", "recipe"));
      ++recipes;
    } else {
      CHECK_NOTHROW(load_config(p.string()));
      ++configs;
    }
  }
  CHECK(configs >= 8);
  CHECK(presets >= 8);
  CHECK(recipes >= 2);
}
