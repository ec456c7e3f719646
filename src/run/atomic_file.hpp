// Files replaced in one step: a reader sees the old file or the new one, never half of one.
// No torch here.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

namespace trainer {

// Calls write(tmp) to write path + ".tmp", then renames the temporary over path.
void replace_atomically(const std::filesystem::path& path,
                        const std::function<void(const std::filesystem::path& tmp)>& write);

// replace_atomically with the given text as the file's content.
void write_atomically(const std::filesystem::path& path, const std::string& text);

}  // namespace trainer
