#pragma once
// What the benchmarks that run LCM over udpm:// share: the repository, the
// private network namespace they re-execute themselves into (DESIGN.md §8),
// and the machine line of their JSON.

#include <sys/utsname.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace frontel::bench {

inline std::string FindRepository() {
  namespace fs = std::filesystem;
  if (const char* dir = std::getenv("FRONTEL_SOURCE_DIR")) return dir;
  for (fs::path p = fs::read_symlink("/proc/self/exe").parent_path(); p.has_parent_path() && p != p.parent_path();
       p = p.parent_path()) {
    if (fs::exists(p / "scripts/isolated.sh")) return p.string();
  }
  throw std::runtime_error("cannot find the repository (set FRONTEL_SOURCE_DIR)");
}

/// True when this network namespace has loopback only (as isolated.sh checks).
inline bool OnlyLoopback() {
  std::ifstream dev("/proc/self/net/dev");
  std::string line;
  int row = 0;
  while (std::getline(dev, line)) {
    if (++row <= 2) continue;
    const std::string name = line.substr(0, line.find(':'));
    if (name.find_first_not_of(' ') == std::string::npos || name.substr(name.find_first_not_of(' ')) != "lo") {
      return false;
    }
  }
  return row > 2;
}

/// Outside a private namespace: re-executes this program with its arguments
/// through scripts/isolated.sh and does not return (97 when that fails).
/// Inside one: returns.
inline void EnterIsolatedNetwork(const std::string& repo, int argc, char** argv, const char* program) {
  const char* isolated = std::getenv("FRONTEL_ISOLATED");
  if (isolated && std::string(isolated) == "1" && OnlyLoopback()) return;
  const std::string script = repo + "/scripts/isolated.sh";
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::vector<char*> args{const_cast<char*>(script.c_str()), const_cast<char*>(self.c_str())};
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  setenv("FRONTEL_SOURCE_DIR", repo.c_str(), 1);
  execv(script.c_str(), args.data());
  std::fprintf(stderr, "%s: cannot run scripts/isolated.sh\n", program);
  std::exit(97);
}

/// "OS, kernel, N cores, CPU model".
inline std::string Machine() {
  utsname u{};
  uname(&u);
  std::string cpu = "unknown cpu";
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line);) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  std::string os = u.sysname;
  std::ifstream release("/etc/os-release");
  for (std::string line; std::getline(release, line);) {
    if (line.rfind("PRETTY_NAME=", 0) == 0) os = line.substr(13, line.size() - 14);
  }
  return os + ", " + u.release + ", " + std::to_string(std::thread::hardware_concurrency()) + " cores, " + cpu;
}

/// Prints the JSON and writes it to `out` (unless empty); 1 when the file
/// cannot be written (named on stderr), else 0: the program's exit status.
inline int WriteJson(const std::string& json, const std::string& out, const char* program) {
  std::printf("%s", json.c_str());
  if (out.empty()) return 0;
  std::ofstream file(out);
  file << json;
  if (!file) {
    std::fprintf(stderr, "%s: cannot write %s\n", program, out.c_str());
    return 1;
  }
  return 0;
}

}  // namespace frontel::bench
