#include "run/atomic_file.hpp"

#include <fstream>
#include <stdexcept>

namespace fs = std::filesystem;

namespace trainer {

void replace_atomically(const fs::path& path, const std::function<void(const fs::path& tmp)>& write) {
  const fs::path tmp = path.string() + ".tmp";
  write(tmp);
  fs::rename(tmp, path);  // atomic on one file system
}

void write_atomically(const fs::path& path, const std::string& text) {
  replace_atomically(path, [&](const fs::path& tmp) {
    std::ofstream os(tmp);
    os << text;
    if (!os) throw std::runtime_error("cannot write " + tmp.string());
  });
}

}  // namespace trainer
