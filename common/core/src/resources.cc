#include "frontel/common/resources.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "frontel/common/config.h"

namespace frontel {

std::string FindResourceDir(const std::string& explicit_dir, const char* env_var,
                            const std::string& relative) {
  namespace fs = std::filesystem;
  if (!explicit_dir.empty()) {
    if (fs::is_directory(explicit_dir)) return explicit_dir;
    throw config::ConfigError(explicit_dir, "folder not found");
  }
  if (const char* env = std::getenv(env_var); env != nullptr && *env != '\0') {
    if (fs::is_directory(env)) return env;
    throw config::ConfigError(env, std::string("folder named by ") + env_var + " not found");
  }
  std::vector<std::string> tried{fs::absolute(relative).string()};
  if (fs::is_directory(relative)) return relative;
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (!error) {
    for (fs::path dir = exe.parent_path(); !dir.empty() && dir != dir.root_path(); dir = dir.parent_path()) {
      const fs::path candidate = dir / relative;
      tried.push_back(candidate.string());
      if (fs::is_directory(candidate)) return candidate.string();
    }
  }
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
  throw config::ConfigError(relative,
                            std::string("folder not found; tried ") + list + " (set " + env_var + ")");
}

}  // namespace frontel
