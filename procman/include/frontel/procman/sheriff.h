#pragma once
// The procman sheriff as a library: holds the desired state of every command
// of a process set, sends each deputy it has heard its full orders (on every
// PM_INFO from it and after every change), and derives each command's state
// from what the deputies report. Single-threaded on the Bus.

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "frontel/common/bus.h"
#include "frontel/procman/channels.h"
#include "frontel/procman/sheriff_config.h"
#include "frontel/procman/signing.h"
#include "procman_lcm/deputy_info_t.hpp"
#include "procman_lcm/orders_t.hpp"
#include "procman_lcm/output_t.hpp"

namespace frontel::procman {

enum class CommandState {
  kUnknown,   ///< its deputy has not reported it (yet)
  kStopped,   ///< not running, as wanted (or ended by itself with exit status 0)
  kFailed,    ///< ended by itself with a non-zero status or a signal
  kStarting,  ///< start or restart sent, not yet confirmed
  kRunning,
  kStopping,    ///< stop sent, still running
  kRespawning,  ///< auto_respawn: ended, the deputy will start it again
};
const char* StateName(CommandState state);

struct SheriffParams {
  std::string sheriff_id;                        ///< "" means "frontel-sheriff@host:pid"
  bool observer = false;                         ///< only watch: never send orders
  std::optional<std::vector<uint8_t>> hmac_key;  ///< sign orders on PM_ORDERS_SIG
  double deputy_timeout_s = 5.0;                 ///< a deputy not heard for this long is "unknown"
};

/// One command as the sheriff sees it.
struct CommandView {
  CommandConfig config;
  CommandState state = CommandState::kUnknown;
  int32_t pid = 0;
  int32_t desired_runid = 0;
  int32_t actual_runid = 0;
  int32_t exit_code = 0;  ///< raw wait status of the last exit
  float cpu_usage = 0;
  int64_t mem_rss_bytes = 0;
  int64_t mem_vsize_bytes = 0;
  int restarts = 0;  ///< new pids seen without a new runid (auto_respawn)
};

class Sheriff {
 public:
  Sheriff(Bus& bus, const SheriffConfig& config, SheriffParams params = {}, ProcmanChannels channels = {});
  ~Sheriff();
  Sheriff(const Sheriff&) = delete;
  Sheriff& operator=(const Sheriff&) = delete;

  const std::string& id() const { return id_; }

  /// Throw std::invalid_argument for an unknown command id or empty group.
  void StartCommand(const std::string& id);
  void StopCommand(const std::string& id);
  void RestartCommand(const std::string& id);
  /// Group paths match their subgroups; "" is every command.
  void StartGroup(const std::string& path);
  void StopGroup(const std::string& path);
  void RestartGroup(const std::string& path);

  std::vector<CommandView> Commands() const;
  CommandView Command(const std::string& id) const;
  /// Deputies heard recently.
  std::vector<std::string> Deputies() const;
  bool HeardDeputy(const std::string& deputy_id) const;
  /// Other sheriffs whose orders were seen on the bus.
  const std::set<std::string>& OtherSheriffs() const { return other_sheriffs_; }

  /// Called for each piece of command output (command_id "" for a deputy's own messages).
  using OutputHandler =
      std::function<void(const std::string& deputy, const std::string& command_id, const std::string& text)>;
  void SetOutputHandler(OutputHandler handler) { output_handler_ = std::move(handler); }

  /// Sends current orders to every deputy heard (also happens on every PM_INFO).
  void SendAllOrders();

 private:
  struct Entry {
    CommandConfig config;
    int32_t desired_runid = 0;
    bool force_quit = true;
    bool adopted = false;  // desired state taken from the deputy's report
    std::optional<procman_lcm::cmd_status_t> reported;
    int32_t last_pid = 0;
    int32_t last_runid = 0;
    int restarts = 0;
  };
  struct DeputyEntry {
    procman_lcm::deputy_info_t info{};
    double heard_s = 0;
  };

  Entry& Find(const std::string& id);
  std::vector<Entry*> InGroup(const std::string& path);
  void Start(Entry& entry);
  void OnInfo(const procman_lcm::deputy_info_t& info);
  void SendOrders(const std::string& deputy_id);
  CommandView View(const Entry& entry) const;

  Bus& bus_;
  SheriffParams params_;
  ProcmanChannels channels_;
  std::string id_;
  std::vector<Entry> entries_;
  std::map<std::string, DeputyEntry> deputies_;
  std::set<std::string> other_sheriffs_;
  OutputHandler output_handler_;
  std::vector<Bus::SubscriptionId> subscriptions_;
};

/// Runs a script of the config, one action at a time, from Step() (call it
/// from the spin loop or a timer). A wait for "running" fails if the command
/// ends (failed or stopped) instead.
class ScriptRunner {
 public:
  ScriptRunner(Sheriff& sheriff, const SheriffConfig& config, const std::string& script,
               double wait_timeout_s = 60);
  /// Advances as far as possible now; returns done().
  bool Step();
  bool done() const { return done_; }
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }
  /// What it is doing, for the status line.
  std::string Describe() const;

 private:
  struct Frame {
    const ScriptConfig* script;
    size_t next;
  };
  bool Waiting();
  void Fail(const ScriptAction& action, const std::string& why);
  std::vector<CommandView> Targets(const ScriptAction& action) const;

  Sheriff& sheriff_;
  const SheriffConfig& config_;
  std::vector<Frame> stack_;
  std::optional<ScriptAction> waiting_;
  double wait_until_s_ = 0;
  double wait_timeout_s_;
  bool done_ = false;
  std::string error_;
};

}  // namespace frontel::procman
