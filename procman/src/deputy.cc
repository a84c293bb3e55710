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

#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/procman/exec_string.h"
#include "proc_usage.h"
#include "procman_lcm/output_t.hpp"

extern char** environ;

namespace frontel::procman {

using procman_lcm::cmd_t;
using procman_lcm::deputy_info_t;
using procman_lcm::orders_t;

namespace {

constexpr double kHousekeepingPeriodS = 0.01;
constexpr double kSignatureKeepS = 5.0;
constexpr size_t kMaxPending = 32;  // bounds what an unsigned flood can make us hold

std::string Hostname() {
  char name[HOST_NAME_MAX + 1] = {};
  if (gethostname(name, sizeof name - 1) != 0 || name[0] == '\0') return "localhost";
  return name;
}

void SignalTree(pid_t leader, int signal) {
  kill(-leader, signal);  // the command's process group (forkpty made it a session leader)
  for (pid_t descendant : internal::Descendants(leader))
    kill(descendant, signal);  // those that left the group
}

}  // namespace

struct Deputy::Command {
  cmd_t cmd{};
  int32_t desired_runid = 0;
  bool force_quit = true;
  bool in_orders = true;  // false: stop, then forget
  int32_t actual_runid = 0;
  pid_t pid = 0;
  int32_t exit_code = 0;
  int pty = -1;
  Bus::FdWatchId pty_watch = 0;
  bool stop_requested = false;
  bool killed = false;
  double kill_at_s = 0;
  double started_s = 0;
  double respawn_at_s = -1;  // < 0: none scheduled
  double backoff_s = 0;
  uint64_t last_ticks = 0;
  double last_ticks_s = 0;
  float cpu_usage = 0;
  int64_t vsize_bytes = 0;
  int64_t rss_bytes = 0;
};

Deputy::Deputy(Bus& bus, DeputyParams params, ProcmanChannels channels)
    : bus_(bus), params_(std::move(params)), channels_(std::move(channels)) {
  id_ = params_.deputy_id.empty() ? Hostname() : params_.deputy_id;
  nonce_ = params_.nonce != 0 ? params_.nonce : static_cast<int64_t>(getpid());
}

Deputy::~Deputy() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
  for (auto id : timers_) bus_.CancelTimer(id);
  for (auto& [name, command] : commands_) {
    if (command->pid > 0) {
      SignalTree(command->pid, SIGKILL);
      waitpid(command->pid, nullptr, 0);
    }
    if (command->pty >= 0) {
      bus_.UnwatchFd(command->pty_watch);
      close(command->pty);
    }
  }
}

bool Deputy::Discover() {
  bool conflict = false;
  const auto subscription = bus_.Subscribe<deputy_info_t>(
      channels_.info,
      [&](const deputy_info_t& info, const MessageInfo&) { conflict |= info.deputy_id == id_; });
  const double end = MonotonicSeconds() + params_.discovery_s;
  double next_announce = 0;
  while (!conflict && MonotonicSeconds() < end) {
    if (MonotonicSeconds() >= next_announce) {
      procman_lcm::discovery_t announce{};
      announce.utime = NowUtime();
      announce.transmitter_id = id_;
      announce.nonce = nonce_;
      bus_.Publish(channels_.discover, announce);
      next_announce = MonotonicSeconds() + params_.discovery_s / 4;
    }
    bus_.SpinOnce(0.02);
  }
  bus_.Unsubscribe(subscription);
  if (conflict) {
    FRONTEL_LOG(Error) << "another deputy already runs as '" << id_ << "'";
  }
  return !conflict;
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
  Hmac mac;
  std::copy(std::begin(sig.hmac), std::end(sig.hmac), mac.begin());
  if (recent_signatures_.size() >= kMaxPending) recent_signatures_.erase(recent_signatures_.begin());
  recent_signatures_.emplace_back(mac, MonotonicSeconds());
  TryPendingOrders(false);
}

void Deputy::TryPendingOrders(bool give_up) {
  const double now = MonotonicSeconds();
  std::erase_if(recent_signatures_, [&](const auto& s) { return now - s.second > kSignatureKeepS; });
  for (auto it = pending_orders_.begin(); it != pending_orders_.end();) {
    const Hmac mac = HmacSha256(*params_.hmac_key, it->bytes.data(), it->bytes.size());
    auto sig = std::find_if(recent_signatures_.begin(), recent_signatures_.end(),
                            [&](const auto& s) { return SameHmac(s.first.data(), mac.data()); });
    if (sig == recent_signatures_.end()) {
      if (give_up && now - it->received_s >= params_.signature_wait_s) {
        orders_t orders{};
        orders.decode(it->bytes.data(), 0, static_cast<int>(it->bytes.size()));
        Refuse("refused orders from sheriff '" + orders.sheriff_id + "': no valid signature on " +
                   channels_.orders_sig + " (unsigned or wrong key)",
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

  int master = -1;
  const pid_t pid = forkpty(&master, nullptr, nullptr, nullptr);
  if (pid < 0) {
    AppendOutput(id, std::string("frontel-deputy: forkpty failed: ") + std::strerror(errno) + "\n");
    command.exit_code = W_EXITCODE(127, 0);
    return;
  }
  if (pid == 0) {
    // Child: a new session and process group on the pty's slave side.
    termios tty;
    if (tcgetattr(STDIN_FILENO, &tty) == 0) {
      tty.c_lflag &= ~static_cast<tcflag_t>(ECHO);
      tty.c_oflag &= ~static_cast<tcflag_t>(ONLCR);  // "\n", not "\r\n", in the output
      tcsetattr(STDIN_FILENO, TCSANOW, &tty);
    }
    sigset_t all;
    sigemptyset(&all);
    sigprocmask(SIG_SETMASK, &all, nullptr);
    for (int s = 1; s < NSIG; ++s) signal(s, SIG_DFL);
    close_range(3, ~0U, 0);  // the LCM sockets and other ptys are not the child's
    execvpe(argv[0], argv.data(), envp.data());
    const int err = errno;
    (void)!write(STDOUT_FILENO, exec_failed.data(), exec_failed.size());
    const char* reason = strerror(err);
    (void)!write(STDOUT_FILENO, reason, strlen(reason));
    (void)!write(STDOUT_FILENO, "\n", 1);
    _exit(127);
  }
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
  command.last_ticks_s = 0;
  command.cpu_usage = 0;
  pid_to_command_[pid] = id;
  ++counters_.starts;
  FRONTEL_LOG(Info) << "started '" << id << "' (runid " << command.actual_runid << ", pid " << pid
                    << "): " << command.cmd.exec_str;
}

void Deputy::StopProcess(Command& command) {
  const int signal = command.cmd.stop_signal > 0 ? command.cmd.stop_signal : SIGINT;
  const double allowed_s = command.cmd.stop_time_allowed > 0 && std::isfinite(command.cmd.stop_time_allowed)
                               ? command.cmd.stop_time_allowed
                               : params_.default_stop_time_allowed_s;
  SignalTree(command.pid, signal);
  command.stop_requested = true;
  command.kill_at_s = MonotonicSeconds() + allowed_s;
  info_dirty_ = true;
}

void Deputy::OnProcessExit(Command& command, int status) {
  const double ran_s = MonotonicSeconds() - command.started_s;
  kill(-command.pid, SIGKILL);  // whatever the command left behind in its group
  pid_to_command_.erase(command.pid);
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
      SignalTree(command->pid, SIGKILL);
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
  const double now = MonotonicSeconds();
  const double ticks_per_s = static_cast<double>(sysconf(_SC_CLK_TCK));
  for (auto& [name, command] : commands_) {
    if (command->pid == 0) continue;
    const auto usage = internal::ReadProcessUsage(command->pid);
    if (!usage) continue;
    if (command->last_ticks_s > 0 && now > command->last_ticks_s) {
      command->cpu_usage = static_cast<float>((usage->cpu_ticks - command->last_ticks) / ticks_per_s /
                                              (now - command->last_ticks_s));
    }
    command->last_ticks = usage->cpu_ticks;
    command->last_ticks_s = now;
    command->vsize_bytes = usage->vsize_bytes;
    command->rss_bytes = usage->rss_bytes;
  }
  if (const auto host = internal::ReadHostCpu()) {
    if (host->total > last_host_total_ && last_host_total_ > 0) {
      cpu_load_ = static_cast<float>(static_cast<double>(host->busy - last_host_busy_) /
                                     static_cast<double>(host->total - last_host_total_));
    }
    last_host_busy_ = host->busy;
    last_host_total_ = host->total;
  }
  last_usage_s_ = now;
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
  bus_.Publish(channels_.info, MakeInfo());
}

}  // namespace frontel::procman
