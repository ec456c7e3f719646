// Trainer config: defaults, JSON mirror, and errors that name the key.
#include <catch2/catch.hpp>

#include "config/config.hpp"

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
  CHECK(c.train.reference_kp == 1.4);
  CHECK(c.train.reference_ki == 0.1);
  CHECK(parse_config("{}", "cfg.json").train.reference_kp == 1.3);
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
