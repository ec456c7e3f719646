// Trainer config: defaults, JSON mirror, and errors that name the key.
#include <catch2/catch.hpp>

#include "config.hpp"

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
  CHECK_THAT(error_of(R"({"agent": {"gamma": 1.0}})"), Catch::Contains("'agent.gamma' must be in [0, 1)"));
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
