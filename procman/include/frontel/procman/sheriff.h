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

#include "frontel/bus/bus.h"
#include "frontel/procman/channels.h"
#include "frontel/procman/sheriff_config.h"
#include "frontel/procman/signing.h"
#include "procman_lcm/deputy_info_t.hpp"
#include "procman_lcm/info_sig_t.hpp"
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
  std::string sheriff_id;  ///< "" means "frontel-sheriff@host:pid"
  bool observer = false;   ///< only watch: never send orders
  /// Sign orders on PM_ORDERS_SIG, and trust only signed PM_INFO of deputies
  /// that sign theirs: a command is adopted (kept running when the sheriff
  /// starts) only from a signed report; a deputy that never signs (a plain
  /// procman deputy) is driven, but nothing of it is adopted.
  std::optional<std::vector<uint8_t>> hmac_key;
  double deputy_timeout_s = 5.0;  ///< a deputy not heard for this long is "unknown"
  double signature_wait_s = 0.5;  ///< with a key: how long a PM_INFO waits for its signature
  /// With a key: signed PM_INFO dated further from now (either way) is
  /// ignored, so a captured report cannot be replayed later.
  double info_max_age_s = 10.0;
};

/// One command as the sheriff sees it.
struct CommandView {
  CommandConfig config;
  CommandState state = CommandState::kUnknown;
  int32_t pid = 0;
  int32_t desired_runid = 0;
  int32_t actual_runid = 0;
  int32_t exit_code = 0;  ///< raw wait status of the last exit
  float cpu_usage = 0;    ///< share of the host's CPU time (all cores), 0..1, as procman reports it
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
  /// PM_INFO messages ignored: unsigned for a deputy that signs, too old, or replayed (with a key).
  int64_t infos_refused() const { return infos_refused_; }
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
    bool trusted_heard = false;     // a report adoption may rely on (signed, or no key)
    int64_t session = 0;            // from its last signed PM_INFO; 0: it never signed
    int64_t last_signed_utime = 0;  // of that PM_INFO
    std::set<std::string> warned;   // refusal kinds said once
  };
  struct PendingInfo {
    std::vector<uint8_t> bytes;
    procman_lcm::deputy_info_t info;
    double received_s;
  };
  struct InfoSignature {
    Hmac mac;
    std::string deputy_id;
    int64_t session;
    double received_s;
  };

  Entry& Find(const std::string& id);
  std::vector<Entry*> InGroup(const std::string& path);
  void Start(Entry& entry);
  void OnInfoRaw(const uint8_t* data, size_t size, const MessageInfo& message);
  void OnInfoSignature(const procman_lcm::info_sig_t& sig);
  void TryPendingInfos(bool give_up);
  void AcceptSignedInfo(const procman_lcm::deputy_info_t& info, int64_t session);
  void AcceptUnsignedInfo(const procman_lcm::deputy_info_t& info);
  void RefuseInfo(const std::string& deputy_id, const std::string& kind, const std::string& why);
  void OnInfo(const procman_lcm::deputy_info_t& info, bool trusted);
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
  std::vector<PendingInfo> pending_infos_;
  std::vector<InfoSignature> info_signatures_;
  int64_t infos_refused_ = 0;
  std::vector<Bus::SubscriptionId> subscriptions_;
  std::vector<Bus::TimerId> timers_;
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
