// Reading, writing and checking the trainer's configuration (schema.hpp): JSON sections env,
// agent, train, output and context. A config is resolved in layers, each over the last:
//   the defaults < env.preset (its env, its controller as train.reference_*) < "recipe"
//   < the config's own sections < --set overrides,
// and the result is written whole (--dump-config, a run's config.json), without preset or
// recipe, so that it stands alone. Unknown keys, wrong types and out-of-range values are
// errors that name the key. No torch here.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "config/schema.hpp"
#include "pendulum/context.hpp"

namespace trainer {

// A config problem: the message names the key. Exit status 2.
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The layers above, resolved from the JSON text and `overrides` ("SECTION.KEY=VALUE", as
// train --set takes them), all validated alike; `source` names the file in messages.
Config parse_config(const std::string& json_text, const std::string& source,
                    const std::vector<std::string>& overrides = {});
Config load_config(const std::string& path, const std::vector<std::string>& overrides = {});
std::string config_to_json(const Config& c);  // the full resolved config, pretty-printed
// Throws ConfigError naming the first field outside its Rule, or the first broken rule that
// relates two fields.
void validate(const Config& c);
// What only a training run needs, beyond validate: an init_gain where init_policy asks for one
// (a --dump-config of such a config is how the launch learns that it must compute it).
void validate_for_training(const Config& c);
// The validated context of c (empty when c.context is).
pendulum::Context make_context(const Config& c);

}  // namespace trainer
