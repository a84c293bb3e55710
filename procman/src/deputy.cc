#include "frontel/procman/deputy.h"

#include <fcntl.h>
#include <pty.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <csignal>
#include <cstring>
#include <limits>
#include <random>

#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/procman/exec_string.h"
#include "frontel/procman/proc_usage.h"
#include "procman_lcm/info_sig_t.hpp"
#include "procman_lcm/output_t.hpp"
#include "shepherd.h"

extern char** environ;

namespace frontel::procman {

using procman_lcm::cmd_t;
using procman_lcm::deputy_info_t;
using procman_lcm::orders_t;

namespace {

constexpr double kHousekeepingPeriodS = 0.01;
constexpr double kDiscoveryAnnounceS = 0.2;  // procman's deputy announces every 200 ms
constexpr double kSignatureKeepS = 5.0;
constexpr size_t kMaxPending = 32;  // bounds what an unsigned flood can make us hold

std::string Hostname() {
  char name[HOST_NAME_MAX + 1] = {};
  if (gethostname(name, sizeof name - 1) != 0 || name[0] == '\0') return "localhost";
  return name;
}

// Reads one int32 (host order) written by the shepherd; false at EOF.
bool ReadInt32(int fd, int32_t& value) {
  size_t got = 0;
  auto* bytes = reinterpret_cast<char*>(&value);
  while (got < sizeof value) {
    const ssize_t n = read(fd, bytes + got, sizeof value - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    got += static_cast<size_t>(n);
  }
  return true;
}

// Random, so two deputies on different hosts with the same pid still differ.
int64_t RandomNonZero() {
  std::random_device device;
  std::uniform_int_distribution<int64_t> any(1, std::numeric_limits<int64_t>::max());
  return any(device);
}

}  // namespace

struct Deputy::Command {
  cmd_t cmd{};
  int32_t desired_runid = 0;
  bool force_quit = true;
  bool in_orders = true;  // false: stop, then forget
  int32_t actual_runid = 0;
  pid_t pid = 0;       // the command's main process (what PM_INFO reports)
  pid_t shepherd = 0;  // its parent, our child (shepherd.h)
  int status_fd = -1;  // from the shepherd: the command's wait status when it ends
  int32_t exit_code = 0;
  int pty = -1;
  Bus::FdWatchId pty_watch = 0;
  bool stop_requested = false;
  bool killed = false;
  double kill_at_s = 0;
  double started_s = 0;
  double respawn_at_s = -1;  // < 0: none scheduled
  double backoff_s = 0;
  uint64_t last_ticks = 0;       // the process's CPU ticks at the last sample
  uint64_t last_host_total = 0;  // the host's total ticks then (0: no sample yet)
  float cpu_usage = 0;
  int64_t vsize_bytes = 0;
  int64_t rss_bytes = 0;
};

// The command's process group (it is a session leader), then every process
// below its shepherd that is not in that group: those that left it, with
// setsid and a double fork too, since they are re-parented to the shepherd.
// Each process is signalled once: many programs take a second SIGINT as
// "quit now".
void Deputy::SignalTree(const Command& command, int signal) {
  kill(-command.pid, signal);
  for (const auto& process : internal::Descendants(command.shepherd)) {
    if (process.pgid != command.pid) kill(process.pid, signal);
  }
}

Deputy::Deputy(Bus& bus, DeputyParams params, ProcmanChannels channels)
    : bus_(bus), params_(std::move(params)), channels_(std::move(channels)) {
  id_ = params_.deputy_id.empty() ? Hostname() : params_.deputy_id;
  nonce_ = params_.nonce != 0 ? params_.nonce : RandomNonZero();
  session_ = RandomNonZero();
}

Deputy::~Deputy() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
  for (auto id : timers_) bus_.CancelTimer(id);
  for (auto& [name, command] : commands_) {
    if (command->pid > 0) {
      SignalTree(*command, SIGKILL);
      waitpid(command->shepherd, nullptr, 0);  // it reaps and kills the rest, then ends
      close(command->status_fd);
    }
    if (command->pty >= 0) {
      bus_.UnwatchFd(command->pty_watch);
      close(command->pty);
    }
  }
}

bool Deputy::Discover() {
  // As procman's deputy does during its discovery window: a PM_INFO from a
  // deputy with our id means one already runs; a PM_DISCOVER with our id and
  // another nonce means one is starting right now (then both give up).
  std::string conflict;
  const auto info_subscription =
      bus_.Subscribe<deputy_info_t>(channels_.info, [&](const deputy_info_t& info, const MessageInfo&) {
        if (info.deputy_id == id_ && conflict.empty()) conflict = "it answered on " + channels_.info;
      });
  const auto discover_subscription = bus_.Subscribe<procman_lcm::discovery_t>(
      channels_.discover, [&](const procman_lcm::discovery_t& other, const MessageInfo&) {
        if (other.transmitter_id == id_ && other.nonce != nonce_ && conflict.empty()) {
          conflict =
              "it is starting too (" + channels_.discover + " nonce " + std::to_string(other.nonce) + ")";
        }
      });
  auto announce = [&] {
    procman_lcm::discovery_t message{};
    message.utime = NowUtime();
    message.transmitter_id = id_;
    message.nonce = nonce_;
    bus_.Publish(channels_.discover, message);
  };
  const double end = MonotonicSeconds() + params_.discovery_s;
  double next_announce = 0;
  while (conflict.empty() && MonotonicSeconds() < end) {
    if (MonotonicSeconds() >= next_announce) {
      announce();
      next_announce = MonotonicSeconds() + kDiscoveryAnnounceS;
    }
    bus_.SpinOnce(0.02);
  }
  bus_.Unsubscribe(info_subscription);
  bus_.Unsubscribe(discover_subscription);
  // Once more, so that a twin that announced itself hears of us within its own window too.
  if (!conflict.empty()) announce();
  if (!conflict.empty()) {
    FRONTEL_LOG(Error) << "another deputy runs as '" << id_ << "': " << conflict;
  }
  return conflict.empty();
}

void Deputy::Start() {
  if (started_) return;
  started_ = true;
  subscriptions_.push_back(bus_.SubscribeRaw(
      channels_.orders,
      [this](const uint8_t* data, size_t size, const MessageInfo& info) { OnOrdersRaw(data, size, info); }));
  if (params_.hmac_key) {
    subscriptions_.push_back(bus_.Subscribe<procman_lcm::orders_sig_t>(
        channels_.orders_sig,
        [this](const procman_lcm::orders_sig_t& sig, const MessageInfo&) { OnSignature(sig); }));
  }
  subscriptions_.push_back(bus_.Subscribe<procman_lcm::discovery_t>(
      channels_.discover,
      [this](const procman_lcm::discovery_t&, const MessageInfo&) { info_dirty_ = true; }));
  timers_.push_back(bus_.AddTimer(kHousekeepingPeriodS, [this] { Housekeeping(); }));
  timers_.push_back(bus_.AddTimer(params_.info_period_s, [this] {
    UpdateUsage();
    PublishInfo();
  }));
  FRONTEL_LOG(Info) << "deputy '" << id_ << "' ready" << (params_.allowed_exec ? ", allow-list mode" : "")
                    << (params_.hmac_key ? ", signed orders only" : "");
}

void Deputy::StopAll() {
  stopping_all_ = true;
  for (auto& [name, command] : commands_) Reconcile(*command);
}

bool Deputy::AllStopped() const {
  return std::all_of(commands_.begin(), commands_.end(), [](const auto& c) { return c.second->pid == 0; });
}

// ---- orders -------------------------------------------------------------

void Deputy::OnOrdersRaw(const uint8_t* data, size_t size, const MessageInfo& info) {
  orders_t orders{};
  if (!bus_.Decode(data, size, info.channel, orders)) return;
  if (orders.deputy_id != id_ || stopping_all_) return;
  if (!params_.hmac_key) {
    ApplyOrders(orders);
    return;
  }
  if (pending_orders_.size() >= kMaxPending) pending_orders_.erase(pending_orders_.begin());
  pending_orders_.push_back({std::vector<uint8_t>(data, data + size), MonotonicSeconds()});
  TryPendingOrders(false);
}

void Deputy::OnSignature(const procman_lcm::orders_sig_t& sig) {
  if (sig.deputy_id != id_) return;
  Signature signature{};
  std::copy(std::begin(sig.hmac), std::end(sig.hmac), signature.mac.begin());
  signature.session = sig.deputy_session;
  signature.received_s = MonotonicSeconds();
  if (recent_signatures_.size() >= kMaxPending) recent_signatures_.erase(recent_signatures_.begin());
  recent_signatures_.push_back(signature);
  TryPendingOrders(false);
}

void Deputy::TryPendingOrders(bool give_up) {
  const double now = MonotonicSeconds();
  std::erase_if(recent_signatures_, [&](const Signature& s) { return now - s.received_s > kSignatureKeepS; });
  for (auto it = pending_orders_.begin(); it != pending_orders_.end();) {
    const Hmac mac = SignOrders(*params_.hmac_key, session_, it->bytes.data(), it->bytes.size());
    auto sig = std::find_if(recent_signatures_.begin(), recent_signatures_.end(), [&](const Signature& s) {
      return s.session == session_ && SameHmac(s.mac.data(), mac.data());
    });
    if (sig == recent_signatures_.end()) {
      if (give_up && now - it->received_s >= params_.signature_wait_s) {
        orders_t orders{};
        orders.decode(it->bytes.data(), 0, static_cast<int>(it->bytes.size()));
        // Signed with the key, but for another session: captured before this
        // deputy started (a replay), or from a sheriff that has not heard
        // this run's PM_INFO yet (it will, within a second).
        const bool other_session =
            std::any_of(recent_signatures_.begin(), recent_signatures_.end(), [&](const Signature& s) {
              if (s.session == session_) return false;
              const Hmac theirs =
                  SignOrders(*params_.hmac_key, s.session, it->bytes.data(), it->bytes.size());
              return SameHmac(s.mac.data(), theirs.data());
            });
        Refuse("refused orders from sheriff '" + orders.sheriff_id + "': " +
                   (other_session
                        ? "signed for an earlier run of this deputy (replayed, or the sheriff has "
                          "not heard this run yet)"
                        : "no valid signature on " + channels_.orders_sig + " (unsigned or wrong key)"),
               true);
        it = pending_orders_.erase(it);
      } else {
        ++it;
      }
      continue;
    }
    recent_signatures_.erase(sig);
    orders_t orders{};
    orders.decode(it->bytes.data(), 0, static_cast<int>(it->bytes.size()));
    it = pending_orders_.erase(it);
    const double ahead_s = (orders.utime - NowUtime()) / 1e6;
    if (ahead_s > params_.orders_max_future_s) {
      Refuse("refused signed orders from sheriff '" + orders.sheriff_id + "': dated " +
                 std::to_string(static_cast<int64_t>(std::ceil(ahead_s))) + " s in the future (more than " +
                 std::to_string(static_cast<int>(params_.orders_max_future_s)) + " s: clock skew?)",
             true);
      continue;
    }
    if (orders.utime <= last_signed_utime_) {
      Refuse("refused signed orders from sheriff '" + orders.sheriff_id +
                 "': replayed (not newer than the last)",
             true);
      continue;
    }
    last_signed_utime_ = orders.utime;
    ApplyOrders(orders);
  }
}

void Deputy::Refuse(const std::string& why, bool whole_orders) {
  if (whole_orders) {
    ++counters_.orders_refused;
  } else {
    ++counters_.commands_refused;
    if (!reported_refusals_.insert(why).second) return;  // said once per distinct refusal
  }
  counters_.last_refusal = why;
  FRONTEL_LOG(Warn) << why;
  AppendOutput("", "frontel-deputy " + id_ + ": " + why + "\n");
  FlushOutput();
}

std::optional<std::string> Deputy::CheckCommand(const cmd_t& cmd) const {
  if (cmd.command_id.empty()) return "a command with an empty command_id";
  if (cmd.stop_signal < 0 || cmd.stop_signal > 64) {
    return "command '" + cmd.command_id + "': stop_signal " + std::to_string(cmd.stop_signal) +
           " is not a signal";
  }
  if (params_.allowed_exec && !params_.allowed_exec->count(cmd.exec_str)) {
    return "refused command '" + cmd.command_id + "': exec string '" + cmd.exec_str +
           "' is not in the allow-list";
  }
  return std::nullopt;
}

void Deputy::ApplyOrders(const orders_t& orders) {
  const double age_s = (NowUtime() - orders.utime) / 1e6;
  if (age_s > params_.orders_max_age_s) {
    Refuse("ignored orders from sheriff '" + orders.sheriff_id + "': older than " +
               std::to_string(static_cast<int>(params_.orders_max_age_s)) + " s (clock skew or replay?)",
           true);
    return;
  }
  std::set<std::string> ids;
  for (const auto& desired : orders.cmds) {
    if (!ids.insert(desired.cmd.command_id).second) {
      Refuse("refused orders from sheriff '" + orders.sheriff_id + "': command '" + desired.cmd.command_id +
                 "' appears twice",
             true);
      return;
    }
  }
  ++counters_.orders_accepted;
  for (auto& [name, command] : commands_) command->in_orders = false;
  for (const auto& desired : orders.cmds) {
    if (auto problem = CheckCommand(desired.cmd)) {
      Refuse(*problem, false);
      continue;
    }
    auto& slot = commands_[desired.cmd.command_id];
    if (!slot) {
      slot = std::make_unique<Command>();
      slot->backoff_s = params_.respawn_backoff_min_s;
      info_dirty_ = true;
    }
    Command& command = *slot;
    command.cmd = desired.cmd;  // a changed exec_str takes effect at the next start
    if (command.desired_runid != desired.desired_runid || command.force_quit != desired.force_quit) {
      info_dirty_ = true;
    }
    command.desired_runid = desired.desired_runid;
    command.force_quit = desired.force_quit;
    command.in_orders = true;
  }
  for (auto& [name, command] : commands_) Reconcile(*command);
}

// ---- processes ----------------------------------------------------------

void Deputy::Reconcile(Command& command) {
  if (command.pid != 0) {
    const bool restart = command.desired_runid != command.actual_runid && command.desired_runid != 0;
    if (!command.stop_requested && (!command.in_orders || command.force_quit || stopping_all_ || restart)) {
      StopProcess(command);
    }
    return;
  }
  if (!command.in_orders || stopping_all_ || command.force_quit) {
    command.respawn_at_s = -1;
    return;
  }
  if (command.desired_runid != command.actual_runid) {
    command.respawn_at_s = -1;
    command.backoff_s = params_.respawn_backoff_min_s;
    command.actual_runid = command.desired_runid;
    StartProcess(command);
  } else if (command.respawn_at_s >= 0 && MonotonicSeconds() >= command.respawn_at_s) {
    command.respawn_at_s = -1;
    ++counters_.respawns;
    StartProcess(command);
  }
}

void Deputy::StartProcess(Command& command) {
  const std::string& id = command.cmd.command_id;
  info_dirty_ = true;
  if (command.pty >= 0) {  // output of the previous run still buffered
    ReadPty(command);
    ClosePty(command);
  }
  ExecCommand exec;
  try {
    exec = ParseExecString(command.cmd.exec_str);
  } catch (const std::exception& e) {
    AppendOutput(id, std::string("frontel-deputy: cannot start: ") + e.what() + "\n");
    command.exit_code = W_EXITCODE(127, 0);
    return;
  }
  // Everything the child needs is built before fork: after it, only
  // async-signal-safe calls.
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    const std::string name = entry.substr(0, entry.find('='));
    const bool overridden = std::any_of(exec.environment.begin(), exec.environment.end(),
                                        [&](const auto& kv) { return kv.first == name; });
    if (!overridden) env_strings.push_back(entry);
  }
  for (const auto& [name, value] : exec.environment) env_strings.push_back(name + "=" + value);
  std::vector<char*> envp, argv;
  for (auto& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  for (auto& s : exec.argv) argv.push_back(s.data());
  argv.push_back(nullptr);
  const std::string exec_failed = "frontel-deputy: cannot execute '" + exec.argv[0] + "': ";

  int master = -1, slave = -1;
  if (openpty(&master, &slave, nullptr, nullptr, nullptr) != 0) {
    AppendOutput(id, std::string("frontel-deputy: openpty failed: ") + std::strerror(errno) + "\n");
    command.exit_code = W_EXITCODE(127, 0);
    return;
  }
  termios tty;
  if (tcgetattr(slave, &tty) == 0) {
    tty.c_lflag &= ~static_cast<tcflag_t>(ECHO);
    tty.c_oflag &= ~static_cast<tcflag_t>(ONLCR);  // "\n", not "\r\n", in the output
    tcsetattr(slave, TCSANOW, &tty);
  }
  int status_pipe[2];
  if (pipe2(status_pipe, O_CLOEXEC) != 0) {
    AppendOutput(id, std::string("frontel-deputy: pipe failed: ") + std::strerror(errno) + "\n");
    close(master);
    close(slave);
    command.exit_code = W_EXITCODE(127, 0);
    return;
  }
  internal::ShepherdPlan plan;
  plan.pty_slave = slave;
  plan.status_fd = status_pipe[1];
  plan.argv = argv.data();
  plan.envp = envp.data();
  plan.exec_failed = exec_failed.data();
  plan.exec_failed_size = exec_failed.size();
  const pid_t shepherd = fork();
  if (shepherd == 0) internal::RunShepherd(plan);
  const int fork_errno = errno;
  close(slave);
  close(status_pipe[1]);
  int32_t pid = -1;
  if (shepherd > 0 && !ReadInt32(status_pipe[0], pid)) pid = -EIO;
  if (shepherd < 0 || pid <= 0) {
    const int err = shepherd < 0 ? fork_errno : -pid;
    AppendOutput(id, std::string("frontel-deputy: fork failed: ") + std::strerror(err) + "\n");
    if (shepherd > 0) waitpid(shepherd, nullptr, 0);
    close(status_pipe[0]);
    close(master);
    command.exit_code = W_EXITCODE(127, 0);
    return;
  }
  command.shepherd = shepherd;
  command.status_fd = status_pipe[0];
  fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
  fcntl(master, F_SETFD, FD_CLOEXEC);
  command.pid = pid;
  command.pty = master;
  command.pty_watch = bus_.WatchFd(master, [this, id] {
    auto it = commands_.find(id);
    if (it != commands_.end()) ReadPty(*it->second);
  });
  command.stop_requested = false;
  command.killed = false;
  command.started_s = MonotonicSeconds();
  command.last_ticks = 0;
  command.last_host_total = 0;
  command.cpu_usage = 0;
  pid_to_command_[shepherd] = id;
  ++counters_.starts;
  FRONTEL_LOG(Info) << "started '" << id << "' (runid " << command.actual_runid << ", pid " << pid
                    << ", shepherd " << shepherd << "): " << command.cmd.exec_str;
}

void Deputy::StopProcess(Command& command) {
  const int signal = command.cmd.stop_signal > 0 ? command.cmd.stop_signal : SIGINT;
  const double allowed_s = command.cmd.stop_time_allowed > 0 && std::isfinite(command.cmd.stop_time_allowed)
                               ? command.cmd.stop_time_allowed
                               : params_.default_stop_time_allowed_s;
  SignalTree(command, signal);
  command.stop_requested = true;
  command.kill_at_s = MonotonicSeconds() + allowed_s;
  info_dirty_ = true;
}

void Deputy::OnProcessExit(Command& command, int shepherd_status) {
  const double ran_s = MonotonicSeconds() - command.started_s;
  // The shepherd reports the command's status once nothing of it is left.
  // Without a report the shepherd itself was killed: what it leaves is
  // re-parented above it, out of reach, so its process group at least goes.
  int32_t status = 0;
  if (!ReadInt32(command.status_fd, status)) {
    status = shepherd_status;
    kill(-command.pid, SIGKILL);
    AppendOutput(command.cmd.command_id, "frontel-deputy: the command's shepherd ended unexpectedly\n");
  }
  close(command.status_fd);
  command.status_fd = -1;
  pid_to_command_.erase(command.shepherd);
  command.shepherd = 0;
  command.pid = 0;
  command.exit_code = status;
  command.cpu_usage = 0;
  command.vsize_bytes = command.rss_bytes = 0;
  info_dirty_ = true;
  FRONTEL_LOG(Info) << "'" << command.cmd.command_id << "' ended: "
                    << (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                          : "signal " + std::to_string(WTERMSIG(status)));
  const bool wanted = command.in_orders && !command.force_quit && !stopping_all_ &&
                      command.desired_runid == command.actual_runid;
  if (!command.stop_requested && wanted && command.cmd.auto_respawn) {
    if (ran_s >= params_.respawn_reset_after_s) command.backoff_s = params_.respawn_backoff_min_s;
    command.respawn_at_s = MonotonicSeconds() + command.backoff_s;
    command.backoff_s = std::min(command.backoff_s * 2, params_.respawn_backoff_max_s);
  }
  command.stop_requested = false;
  Reconcile(command);
}

void Deputy::Reap() {
  // Our own children first, by pid: another Deputy in this process has its own.
  std::vector<std::pair<pid_t, int>> ended;
  for (const auto& [pid, id] : pid_to_command_) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) ended.emplace_back(pid, status);
  }
  // Descendants re-parented to a subreaper process would stay zombies.
  if (params_.reap_orphans) {
    int status = 0;
    for (pid_t pid; (pid = waitpid(-1, &status, WNOHANG)) > 0;) {
      if (pid_to_command_.count(pid)) ended.emplace_back(pid, status);
    }
  }
  for (const auto& [pid, status] : ended) {
    auto it = pid_to_command_.find(pid);
    if (it == pid_to_command_.end()) continue;
    auto command = commands_.find(it->second);
    if (command == commands_.end()) {
      pid_to_command_.erase(it);
      continue;
    }
    OnProcessExit(*command->second, status);
  }
}

void Deputy::ReadPty(Command& command) {
  char buffer[4096];
  for (int reads = 0; reads < 16 && command.pty >= 0; ++reads) {
    const ssize_t n = read(command.pty, buffer, sizeof buffer);
    if (n > 0) {
      AppendOutput(command.cmd.command_id, std::string(buffer, static_cast<size_t>(n)));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
    ClosePty(command);  // EIO or EOF: every process holding the slave side is gone
  }
}

void Deputy::ClosePty(Command& command) {
  if (command.pty < 0) return;
  bus_.UnwatchFd(command.pty_watch);
  close(command.pty);
  command.pty = -1;
}

void Deputy::Housekeeping() {
  Reap();
  const double now = MonotonicSeconds();
  for (auto& [name, command] : commands_) {
    if (command->pid != 0 && command->stop_requested && !command->killed && now >= command->kill_at_s) {
      SignalTree(*command, SIGKILL);
      command->killed = true;
      ++counters_.kills;
      AppendOutput(name, "frontel-deputy: killed (SIGKILL) after stop_time_allowed\n");
    }
    Reconcile(*command);
  }
  for (auto it = commands_.begin(); it != commands_.end();) {
    Command& command = *it->second;
    if (!command.in_orders && command.pid == 0) {
      ReadPty(command);
      ClosePty(command);
      it = commands_.erase(it);
      info_dirty_ = true;
    } else {
      ++it;
    }
  }
  if (params_.hmac_key) TryPendingOrders(true);
  if (!pending_output_.empty() && now - oldest_output_s_ >= params_.output_batch_s) FlushOutput();
  if (info_dirty_) PublishInfo();
}

// ---- output and info ----------------------------------------------------

void Deputy::AppendOutput(const std::string& command_id, const std::string& text) {
  if (pending_output_.empty()) oldest_output_s_ = MonotonicSeconds();
  if (!pending_output_.empty() && pending_output_.back().first == command_id) {
    pending_output_.back().second += text;
  } else {
    pending_output_.emplace_back(command_id, text);
  }
  pending_output_bytes_ += text.size();
  if (pending_output_bytes_ >= params_.output_batch_bytes) FlushOutput();
}

void Deputy::FlushOutput() {
  if (pending_output_.empty()) return;
  procman_lcm::output_t output{};
  output.utime = NowUtime();
  output.deputy_id = id_;
  for (auto& [command_id, text] : pending_output_) {
    std::replace(text.begin(), text.end(), '\0', ' ');  // an LCM string ends at NUL
    output.command_ids.push_back(command_id);
    output.text.push_back(std::move(text));
  }
  output.num_commands = static_cast<int16_t>(output.command_ids.size());
  pending_output_.clear();
  pending_output_bytes_ = 0;
  bus_.Publish(channels_.output, output);
}

void Deputy::UpdateUsage() {
  // procman's units: CPU time over the host's CPU time of all cores in the
  // same interval (0..1), for the commands and for the host alike.
  const auto host = internal::ReadHostCpu();
  for (auto& [name, command] : commands_) {
    if (command->pid == 0) continue;
    const auto usage = internal::ReadProcessUsage(command->pid);
    if (!usage || !host) continue;
    if (command->last_host_total > 0) {
      command->cpu_usage =
          internal::CpuFraction(command->last_ticks, usage->cpu_ticks, command->last_host_total, host->total);
    }
    command->last_ticks = usage->cpu_ticks;
    command->last_host_total = host->total;
    command->vsize_bytes = usage->vsize_bytes;
    command->rss_bytes = usage->rss_bytes;
  }
  if (host) {
    if (last_host_total_ > 0) {
      cpu_load_ = internal::CpuFraction(last_host_busy_, host->busy, last_host_total_, host->total);
    }
    last_host_busy_ = host->busy;
    last_host_total_ = host->total;
  }
}

deputy_info_t Deputy::MakeInfo() {
  deputy_info_t info{};
  info.utime = NowUtime();
  info.deputy_id = id_;
  info.cpu_load = cpu_load_;
  const auto memory = internal::ReadHostMemory();
  info.phys_mem_total_bytes = memory.total_bytes;
  info.phys_mem_free_bytes = memory.free_bytes;
  info.swap_total_bytes = memory.swap_total_bytes;
  info.swap_free_bytes = memory.swap_free_bytes;
  for (const auto& [name, command] : commands_) {
    procman_lcm::cmd_status_t status{};
    status.cmd = command->cmd;
    status.pid = command->pid;
    status.actual_runid = command->actual_runid;
    status.exit_code = command->exit_code;
    status.cpu_usage = command->cpu_usage;
    status.mem_vsize_bytes = command->vsize_bytes;
    status.mem_rss_bytes = command->rss_bytes;
    info.cmds.push_back(std::move(status));
  }
  info.ncmds = static_cast<int32_t>(info.cmds.size());
  return info;
}

void Deputy::PublishInfo() {
  info_dirty_ = false;
  const deputy_info_t info = MakeInfo();
  if (!params_.hmac_key) {
    bus_.Publish(channels_.info, info);
    return;
  }
  // Signature first, so a sheriff usually has it when the info arrives.
  std::vector<uint8_t> bytes(static_cast<size_t>(info.getEncodedSize()));
  info.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  procman_lcm::info_sig_t sig{};
  sig.utime = info.utime;
  sig.deputy_id = id_;
  sig.session = session_;
  const Hmac mac = SignInfo(*params_.hmac_key, session_, bytes.data(), bytes.size());
  std::copy(mac.begin(), mac.end(), sig.hmac);
  bus_.Publish(channels_.info_sig, sig);
  bus_.PublishRaw(channels_.info, bytes.data(), bytes.size());
}

}  // namespace frontel::procman
