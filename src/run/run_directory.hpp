// What counts as a run directory, the one kind of directory `train --overwrite` deletes.
// No torch here.
#pragma once

#include <filesystem>

namespace trainer {

// A directory holding a regular file config.json that parses as a JSON object whose "env",
// "agent", "train" and "output" members are all objects: the resolved config train writes
// first into every run directory. Anything else (a missing, unreadable or other config.json,
// a file, a path that does not exist) is not one.
bool is_run_directory(const std::filesystem::path& dir);

}  // namespace trainer
