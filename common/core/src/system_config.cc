#include "frontel/common/system_config.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>

namespace frontel {

const std::vector<std::string>& KnownServices() {
  static const std::vector<std::string> names = {"frontel-sim",    "frontel-sensor",  "frontel-tsdf",
                                                 "frontel-map",    "frontel-scorer",  "frontel-executive",
                                                 "frontel-deputy", "frontel-sheriff", "frontel-bustool", "frontel-eval",
                                                 "frontel-foxglove", "frontel-camera"};
  return names;
}

SystemConfig SystemConfig::LoadFile(const std::string& file) {
  return FromYaml(config::LoadYamlFile(file), file);
}

SystemConfig SystemConfig::FromYaml(const YAML::Node& root, const std::string& source) {
  SystemConfig config;
  config.source_ = source;
  if (!root.IsDefined() || root.IsNull()) return config;
  if (!root.IsMap()) throw config::ConfigError(source, "expected a mapping at the top level");
  for (const auto& entry : root) {
    const std::string key = config::KeyName(entry.first, source);
    if (key != "bus" && key != "channels" && key != "robot" && key != "services") {
      throw config::ConfigError(key, "unknown key (known here: bus, channels, robot, services) in " + source);
    }
  }
  config.bus = config::Load<BusParams>(root["bus"], "bus");
  config.channels = config::Load<ChannelNames>(root["channels"], "channels");
  if (root["robot"]) config.robot_ = root["robot"];  // assigning a missing (invalid) node would throw
  const YAML::Node services = root["services"];
  if (services.IsDefined() && !services.IsNull()) {
    if (!services.IsMap()) throw config::ConfigError("services", "expected a mapping of process names");
    const auto& known = KnownServices();
    for (const auto& entry : services) {
      const std::string name = config::KeyName(entry.first, "services");
      if (std::find(known.begin(), known.end(), name) == known.end()) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        throw config::ConfigError("services." + name, "unknown process (known: " + list + ")");
      }
    }
    config.services_ = services;
  }
  return config;
}

std::string SystemConfig::ResolvePath(const std::string& path) const {
  namespace fs = std::filesystem;
  if (path.empty() || fs::path(path).is_absolute() || source_.empty()) return path;
  return (fs::path(source_).parent_path() / path).string();
}

std::string SystemConfig::EffectiveLcmUrl() const {
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && *env != '\0') return env;
  return bus.lcm_url;
}

std::string SystemConfig::ToString() const {
  return config::ToString(bus, "bus") + config::ToString(channels, "channels");
}

std::string FindSystemConfig(const std::string& explicit_path) {
  namespace fs = std::filesystem;
  std::vector<std::string> tried;
  if (!explicit_path.empty()) {
    if (fs::is_regular_file(explicit_path)) return explicit_path;
    throw config::ConfigError(explicit_path, "config file not found");
  }
  if (const char* env = std::getenv("FRONTEL_CONFIG"); env != nullptr && *env != '\0') {
    if (fs::is_regular_file(env)) return env;
    throw config::ConfigError(env, "config file named by FRONTEL_CONFIG not found");
  }
  const fs::path here = fs::path("config") / "system.yaml";
  tried.push_back(fs::absolute(here).string());
  if (fs::is_regular_file(here)) return here.string();
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (!error) {
    for (fs::path dir = exe.parent_path(); !dir.empty() && dir != dir.root_path(); dir = dir.parent_path()) {
      const fs::path candidate = dir / "config" / "system.yaml";
      tried.push_back(candidate.string());
      if (fs::is_regular_file(candidate)) return candidate.string();
    }
  }
  std::string list;
  for (const auto& t : tried) list += (list.empty() ? "" : ", ") + t;
  throw config::ConfigError("system.yaml",
                            "not found; tried " + list + " (pass --config or set FRONTEL_CONFIG)");
}

}  // namespace frontel
