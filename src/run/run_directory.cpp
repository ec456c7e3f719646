#include "run/run_directory.hpp"

#include <fstream>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace trainer {

bool is_run_directory(const fs::path& dir) {
  std::error_code ec;
  const fs::path config = dir / "config.json";
  if (!fs::is_directory(dir, ec) || !fs::is_regular_file(config, ec)) return false;
  std::ifstream is(config);
  const nlohmann::json j = nlohmann::json::parse(is, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return false;  // also a parse error, which yields a discarded value
  for (const char* section : {"env", "agent", "train", "output"}) {
    const auto it = j.find(section);
    if (it == j.end() || !it->is_object()) return false;
  }
  return true;
}

}  // namespace trainer
