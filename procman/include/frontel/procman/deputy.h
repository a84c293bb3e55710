#pragma once
// The procman deputy as a library: runs the commands a sheriff orders on this
// host, each on its own pty and in its own process group, and reports them on
// PM_INFO. Single-threaded: everything happens in Bus::SpinOnce (handlers,
// timers and the ptys through Bus::WatchFd). Each command runs below a
// shepherd process of its own (src/shepherd.h), so that a stop reaches every
// process it started, daemonised ones included.
//
// It reaps its own children by pid. With reap_orphans it also reaps any child
// of the process (waitpid(-1)): frontel-deputy makes itself a child subreaper,
// so descendants that outlive their command end up here and must not stay
// zombies. Only one Deputy per process may set it.

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/procman/channels.h"
#include "frontel/procman/signing.h"
#include "procman_lcm/deputy_info_t.hpp"
#include "procman_lcm/discovery_t.hpp"
#include "procman_lcm/orders_sig_t.hpp"
#include "procman_lcm/orders_t.hpp"

namespace frontel::procman {

struct DeputyParams {
  std::string deputy_id;           ///< "" means the hostname
  int64_t nonce = 0;               ///< PM_DISCOVER nonce; 0 means a random one
  double discovery_s = 0.5;        ///< how long Discover() listens for a deputy with our id
  double info_period_s = 1.0;      ///< PM_INFO period (and at once after any change)
  double orders_max_age_s = 60.0;  ///< older orders are ignored (and said so on PM_OUTPUT)
  /// Signed orders dated further ahead are refused: with a key, a future
  /// date would otherwise make every later order look like a replay.
  double orders_max_future_s = 5.0;
  double default_stop_time_allowed_s = 7.0;
  double respawn_backoff_min_s = 0.01;  ///< first auto_respawn delay; doubles per crash
  double respawn_backoff_max_s = 1.0;
  double respawn_reset_after_s = 5.0;  ///< a run this long resets the backoff
  size_t output_batch_bytes = 4096;    ///< PM_OUTPUT is sent when this much is pending...
  double output_batch_s = 0.01;        ///< ...or the oldest pending output is this old
  /// Allow-list mode: when set, only these exec strings run.
  std::optional<std::set<std::string>> allowed_exec;
  /// When set, orders need a valid HMAC-SHA256 on PM_ORDERS_SIG, made with
  /// this deputy's session, and every PM_INFO is signed on PM_INFO_SIG.
  std::optional<std::vector<uint8_t>> hmac_key;
  /// How long orders wait for their signature (it may arrive after them).
  double signature_wait_s = 0.5;
  /// Also reap children that are not ours (see above).
  bool reap_orphans = false;
};

/// What a deputy has seen and done; frontel-deputy reports these in its heartbeat.
struct DeputyCounters {
  int64_t orders_accepted = 0;
  int64_t orders_refused = 0;    ///< unsigned, badly signed, replayed, stale or malformed
  int64_t commands_refused = 0;  ///< exec strings not in the allow-list, bad stop_signal
  int64_t starts = 0;
  int64_t respawns = 0;
  int64_t kills = 0;  ///< SIGKILLs after stop_time_allowed
  std::string last_refusal;
};

class Deputy {
 public:
  Deputy(Bus& bus, DeputyParams params, ProcmanChannels channels = {});
  /// Kills (SIGKILL) whatever still runs; call StopAll() and spin first for a clean stop.
  ~Deputy();
  Deputy(const Deputy&) = delete;
  Deputy& operator=(const Deputy&) = delete;

  const std::string& id() const { return id_; }
  /// Random and non-zero, new at every construction (every deputy start):
  /// signed orders name it, so orders signed for an earlier run are refused.
  int64_t session() const { return session_; }

  /// Announces itself on PM_DISCOVER for discovery_s, spinning the bus; false
  /// if a deputy with the same id answered on PM_INFO or announced itself on
  /// PM_DISCOVER with another nonce (then the caller should exit).
  bool Discover();
  /// Starts taking orders and publishing PM_INFO.
  void Start();

  /// Stops every command (stop_signal, then SIGKILL) and takes no more orders.
  void StopAll();
  /// True when no command has a running process.
  bool AllStopped() const;

  const DeputyCounters& counters() const { return counters_; }
  /// The PM_INFO it would publish now.
  procman_lcm::deputy_info_t MakeInfo();

 private:
  struct Command;

  void OnOrdersRaw(const uint8_t* data, size_t size, const MessageInfo& info);
  void OnSignature(const procman_lcm::orders_sig_t& sig);
  void TryPendingOrders(bool give_up);
  void ApplyOrders(const procman_lcm::orders_t& orders);
  void Refuse(const std::string& why, bool whole_orders);
  std::optional<std::string> CheckCommand(const procman_lcm::cmd_t& cmd) const;

  void Housekeeping();
  void Reap();
  void Reconcile(Command& command);
  void StartProcess(Command& command);
  void StopProcess(Command& command);
  void SignalTree(const Command& command, int signal);
  void OnProcessExit(Command& command, int status);
  void ReadPty(Command& command);
  void ClosePty(Command& command);
  void AppendOutput(const std::string& command_id, const std::string& text);
  void FlushOutput();
  void PublishInfo();
  void UpdateUsage();

  Bus& bus_;
  DeputyParams params_;
  ProcmanChannels channels_;
  std::string id_;
  int64_t nonce_;
  int64_t session_;
  bool started_ = false;
  bool stopping_all_ = false;
  bool info_dirty_ = false;
  DeputyCounters counters_;
  std::map<std::string, std::unique_ptr<Command>> commands_;
  std::map<pid_t, std::string> pid_to_command_;

  // Signed mode: orders waiting for their signature and signatures waiting for their orders.
  struct PendingOrders {
    std::vector<uint8_t> bytes;
    double received_s;
  };
  std::vector<PendingOrders> pending_orders_;
  struct Signature {
    Hmac mac;
    int64_t session;  // the deputy session the sheriff signed for
    double received_s;
  };
  std::vector<Signature> recent_signatures_;
  int64_t last_signed_utime_ = 0;
  std::set<std::string> reported_refusals_;

  // Output batching.
  std::vector<std::pair<std::string, std::string>> pending_output_;
  size_t pending_output_bytes_ = 0;
  double oldest_output_s_ = 0;

  // Host usage from /proc.
  uint64_t last_host_busy_ = 0, last_host_total_ = 0;
  float cpu_load_ = 0;

  std::vector<Bus::SubscriptionId> subscriptions_;
  std::vector<Bus::TimerId> timers_;
};

}  // namespace frontel::procman
