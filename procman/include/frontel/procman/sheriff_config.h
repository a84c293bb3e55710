#pragma once
// The sheriff's process-set file (procman's format):
//
//   cmd "id" { exec = "..."; deputy = "host"; auto_respawn = "true";
//              group = "..."; stop_signal = 15; stop_time_allowed = 20; }
//   group "name" { cmd ... group "sub" { ... } }      commands in it get group "name/sub"
//   script "name" { start cmd "x" wait "running"; start group "g"; wait ms 1000;
//                   wait cmd "x" status "running"; stop group "g" wait "stopped";
//                   restart cmd "x"; run_script "other"; }
//
// `host` is accepted as a synonym of `deputy` (procman's own name for it);
// `#` starts a comment. Every error names the file, line and column.

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace frontel::procman {

class ConfigSyntaxError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// procman's defaults (its sheriff's DEFAULT_STOP_SIGNAL and DEFAULT_STOP_TIME_ALLOWED).
constexpr int kDefaultStopSignal = 2;  // SIGINT
constexpr double kDefaultStopTimeAllowedS = 7.0;

struct CommandConfig {
  std::string id;
  std::string exec;
  std::string deputy;
  std::string group;  ///< "a/b" for nested groups, "" for none
  bool auto_respawn = false;
  // Sent explicitly in every order: procman's deputy takes 0 literally (an
  // immediate SIGKILL), and procman's sheriff always sends SIGINT and 7 s.
  int stop_signal = kDefaultStopSignal;
  double stop_time_allowed_s = kDefaultStopTimeAllowedS;
  int line = 0;  ///< where it was defined
};

struct ScriptAction {
  enum class Kind { kStart, kStop, kRestart, kWaitMs, kWaitStatus, kRunScript };
  Kind kind = Kind::kWaitMs;
  enum class Target { kCommand, kGroup, kEverything };
  Target target = Target::kEverything;
  std::string name;         ///< command id, group path or script name
  std::string wait_status;  ///< "running", "stopped" or "" (no wait)
  int64_t wait_ms = 0;
  int line = 0;
};

struct ScriptConfig {
  std::string name;
  std::vector<ScriptAction> actions;
};

struct SheriffConfig {
  std::vector<CommandConfig> commands;
  std::map<std::string, ScriptConfig> scripts;
  std::string source;  ///< file name or "<text>"

  /// Parses and validates (unique ids, known references, no script cycles);
  /// throws ConfigSyntaxError "source:line:column: problem".
  static SheriffConfig Parse(const std::string& text, const std::string& source);
  static SheriffConfig LoadFile(const std::string& path);

  const CommandConfig* FindCommand(const std::string& id) const;
  /// Commands in group `path` or any group below it.
  std::vector<const CommandConfig*> CommandsInGroup(const std::string& path) const;
};

/// True if `group` is `path` or below it ("a/b" is in "a").
bool GroupContains(const std::string& path, const std::string& group);

}  // namespace frontel::procman
