#include "frontel/procman/sheriff.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "frontel/bus/heartbeat.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "procman_lcm/discovery_t.hpp"
#include "procman_lcm/orders_sig_t.hpp"

namespace frontel::procman {

namespace {
constexpr double kPendingCheckS = 0.05;  // how often PM_INFO waiting for a signature is looked at
constexpr double kSignatureKeepS = 5.0;  // a PM_INFO_SIG waits this long for its PM_INFO
constexpr size_t kMaxPendingInfos = 64;  // bounds what a flood can make us hold
}  // namespace

using procman_lcm::deputy_info_t;
using procman_lcm::orders_t;

const char* StateName(CommandState state) {
  switch (state) {
    case CommandState::kUnknown:
      return "unknown";
    case CommandState::kStopped:
      return "stopped";
    case CommandState::kFailed:
      return "failed";
    case CommandState::kStarting:
      return "starting";
    case CommandState::kRunning:
      return "running";
    case CommandState::kStopping:
      return "stopping";
    case CommandState::kRespawning:
      return "respawning";
  }
  return "invalid";
}

Sheriff::Sheriff(Bus& bus, const SheriffConfig& config, SheriffParams params, ProcmanChannels channels)
    : bus_(bus), params_(std::move(params)), channels_(std::move(channels)) {
  id_ = params_.sheriff_id.empty() ? DefaultInstanceId("frontel-sheriff") : params_.sheriff_id;
  for (const auto& command : config.commands) {
    Entry entry;
    entry.config = command;
    entries_.push_back(std::move(entry));
  }
  if (params_.hmac_key) {
    subscriptions_.push_back(bus_.SubscribeRaw(
        channels_.info, [this](const uint8_t* data, size_t size, const MessageInfo& message) {
          OnInfoRaw(data, size, message);
        }));
    subscriptions_.push_back(bus_.Subscribe<procman_lcm::info_sig_t>(
        channels_.info_sig,
        [this](const procman_lcm::info_sig_t& sig, const MessageInfo&) { OnInfoSignature(sig); }));
    timers_.push_back(bus_.AddTimer(kPendingCheckS, [this] { TryPendingInfos(true); }));
  } else {
    subscriptions_.push_back(bus_.Subscribe<deputy_info_t>(
        channels_.info, [this](const deputy_info_t& info, const MessageInfo&) { OnInfo(info, true); }));
  }
  subscriptions_.push_back(
      bus_.Subscribe<orders_t>(channels_.orders, [this](const orders_t& orders, const MessageInfo&) {
        if (orders.sheriff_id == id_ || !other_sheriffs_.insert(orders.sheriff_id).second) return;
        FRONTEL_LOG(Warn) << "another sheriff, '" << orders.sheriff_id << "', sends orders to deputy '"
                          << orders.deputy_id << "': two sheriffs fight over the same deputies";
      }));
  subscriptions_.push_back(bus_.Subscribe<procman_lcm::output_t>(
      channels_.output, [this](const procman_lcm::output_t& output, const MessageInfo&) {
        if (!output_handler_) return;
        const size_t n = std::min(output.command_ids.size(), output.text.size());
        for (size_t i = 0; i < n; ++i)
          output_handler_(output.deputy_id, output.command_ids[i], output.text[i]);
      }));
  // As procman's sheriff does: deputies past their own discovery answer with PM_INFO at once.
  procman_lcm::discovery_t discover{};
  discover.utime = NowUtime();
  discover.transmitter_id = id_;
  discover.nonce = 0;
  bus_.Publish(channels_.discover, discover);
}

Sheriff::~Sheriff() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
  for (auto id : timers_) bus_.CancelTimer(id);
}

Sheriff::Entry& Sheriff::Find(const std::string& id) {
  for (auto& entry : entries_) {
    if (entry.config.id == id) return entry;
  }
  throw std::invalid_argument("no command '" + id + "' in the process set");
}

std::vector<Sheriff::Entry*> Sheriff::InGroup(const std::string& path) {
  std::vector<Entry*> found;
  for (auto& entry : entries_) {
    if (GroupContains(path, entry.config.group)) found.push_back(&entry);
  }
  if (found.empty()) throw std::invalid_argument("no commands in group '" + path + "'");
  return found;
}

void Sheriff::Start(Entry& entry) {
  entry.adopted = true;  // what we order now beats what a later report would have us adopt
  const int32_t reported = entry.reported ? entry.reported->actual_runid : 0;
  entry.desired_runid = std::max(entry.desired_runid, reported) + 1;  // new, so the deputy (re)starts it
  entry.force_quit = false;
}

void Sheriff::StartCommand(const std::string& id) {
  Entry& entry = Find(id);
  if (View(entry).state != CommandState::kRunning || entry.force_quit) Start(entry);
  SendOrders(entry.config.deputy);
}

void Sheriff::StopCommand(const std::string& id) {
  Entry& entry = Find(id);
  entry.force_quit = true;
  entry.adopted = true;
  SendOrders(entry.config.deputy);
}

void Sheriff::RestartCommand(const std::string& id) {
  Entry& entry = Find(id);
  Start(entry);
  SendOrders(entry.config.deputy);
}

void Sheriff::StartGroup(const std::string& path) {
  for (Entry* entry : InGroup(path)) {
    if (View(*entry).state != CommandState::kRunning || entry->force_quit) Start(*entry);
  }
  SendAllOrders();
}

void Sheriff::StopGroup(const std::string& path) {
  for (Entry* entry : InGroup(path)) {
    entry->force_quit = true;
    entry->adopted = true;
  }
  SendAllOrders();
}

void Sheriff::RestartGroup(const std::string& path) {
  for (Entry* entry : InGroup(path)) Start(*entry);
  SendAllOrders();
}

bool Sheriff::HeardDeputy(const std::string& deputy_id) const {
  auto it = deputies_.find(deputy_id);
  return it != deputies_.end() && MonotonicSeconds() - it->second.heard_s < params_.deputy_timeout_s;
}

std::vector<std::string> Sheriff::Deputies() const {
  std::vector<std::string> ids;
  for (const auto& [id, deputy] : deputies_) {
    if (HeardDeputy(id)) ids.push_back(id);
  }
  return ids;
}

void Sheriff::OnInfoRaw(const uint8_t* data, size_t size, const MessageInfo& message) {
  PendingInfo pending{std::vector<uint8_t>(data, data + size), {}, MonotonicSeconds()};
  if (!bus_.Decode(data, size, message.channel, pending.info)) return;
  if (pending_infos_.size() >= kMaxPendingInfos) pending_infos_.erase(pending_infos_.begin());
  pending_infos_.push_back(std::move(pending));
  TryPendingInfos(false);
}

void Sheriff::OnInfoSignature(const procman_lcm::info_sig_t& sig) {
  InfoSignature signature{};
  std::copy(std::begin(sig.hmac), std::end(sig.hmac), signature.mac.begin());
  signature.deputy_id = sig.deputy_id;
  signature.session = sig.session;
  signature.received_s = MonotonicSeconds();
  if (info_signatures_.size() >= kMaxPendingInfos) info_signatures_.erase(info_signatures_.begin());
  info_signatures_.push_back(std::move(signature));
  TryPendingInfos(false);
}

void Sheriff::TryPendingInfos(bool give_up) {
  const double now = MonotonicSeconds();
  std::erase_if(info_signatures_,
                [&](const InfoSignature& s) { return now - s.received_s > kSignatureKeepS; });
  // Taken out first: accepting an info sends orders, and nothing may change the list meanwhile.
  std::vector<std::pair<deputy_info_t, int64_t>> signed_infos;
  std::vector<deputy_info_t> unsigned_infos;
  for (auto it = pending_infos_.begin(); it != pending_infos_.end();) {
    auto sig = std::find_if(info_signatures_.begin(), info_signatures_.end(), [&](const InfoSignature& s) {
      if (s.deputy_id != it->info.deputy_id) return false;
      const Hmac mac = SignInfo(*params_.hmac_key, s.session, it->bytes.data(), it->bytes.size());
      return SameHmac(s.mac.data(), mac.data());
    });
    if (sig != info_signatures_.end()) {
      signed_infos.emplace_back(std::move(it->info), sig->session);
      info_signatures_.erase(sig);
      it = pending_infos_.erase(it);
    } else if (give_up && now - it->received_s >= params_.signature_wait_s) {
      unsigned_infos.push_back(std::move(it->info));
      it = pending_infos_.erase(it);
    } else {
      ++it;
    }
  }
  for (const auto& [info, session] : signed_infos) AcceptSignedInfo(info, session);
  for (const auto& info : unsigned_infos) AcceptUnsignedInfo(info);
}

void Sheriff::RefuseInfo(const std::string& deputy_id, const std::string& kind, const std::string& why) {
  ++infos_refused_;
  if (deputies_[deputy_id].warned.insert(kind).second) FRONTEL_LOG(Warn) << why;
}

void Sheriff::AcceptSignedInfo(const deputy_info_t& info, int64_t session) {
  const double age_s = (NowUtime() - info.utime) / 1e6;
  if (std::abs(age_s) > params_.info_max_age_s) {
    RefuseInfo(info.deputy_id, "age",
               "ignored signed PM_INFO of deputy '" + info.deputy_id + "' dated " +
                   std::to_string(static_cast<int64_t>(age_s)) + " s from now (replayed, or clock skew?)");
    return;
  }
  DeputyEntry& deputy = deputies_[info.deputy_id];
  if (info.utime <= deputy.last_signed_utime) {
    RefuseInfo(
        info.deputy_id, "replay",
        "ignored signed PM_INFO of deputy '" + info.deputy_id + "': not newer than the last (replayed?)");
    return;
  }
  if (deputy.session != 0 && deputy.session != session) {
    FRONTEL_LOG(Info) << "deputy '" << info.deputy_id << "' restarted (new session)";
  }
  deputy.last_signed_utime = info.utime;
  deputy.session = session;
  OnInfo(info, true);
}

void Sheriff::AcceptUnsignedInfo(const deputy_info_t& info) {
  auto it = deputies_.find(info.deputy_id);
  if (it != deputies_.end() && it->second.session != 0) {
    RefuseInfo(info.deputy_id, "unsigned",
               "ignored unsigned PM_INFO for deputy '" + info.deputy_id +
                   "', which signs its reports (forged, or its signature was lost)");
    return;
  }
  OnInfo(info, false);
}

void Sheriff::OnInfo(const deputy_info_t& info, bool trusted) {
  DeputyEntry& deputy = deputies_[info.deputy_id];
  const bool first_trusted = trusted && !deputy.trusted_heard;
  deputy.trusted_heard = deputy.trusted_heard || trusted;
  deputy.info = info;
  deputy.heard_s = MonotonicSeconds();
  for (auto& entry : entries_) {
    if (entry.config.deputy != info.deputy_id) continue;
    entry.reported.reset();
    for (const auto& status : info.cmds) {
      if (status.cmd.command_id == entry.config.id) entry.reported = status;
    }
    if (!entry.reported) continue;
    const auto& r = *entry.reported;
    if (r.pid != 0 && r.pid != entry.last_pid) {
      if (entry.last_pid != 0 && r.actual_runid == entry.last_runid) ++entry.restarts;
      entry.last_pid = r.pid;
    }
    entry.last_runid = r.actual_runid;
    // A deputy already running our command (from an earlier sheriff): keep it
    // running rather than stopping it because our fresh state says "stopped".
    // Only on a report we can trust: with a key, a forged PM_INFO claiming a
    // running pid would otherwise have us sign orders that start it.
    if (!trusted) continue;
    if ((first_trusted || params_.observer) && !entry.adopted && r.pid != 0 &&
        r.cmd.exec_str == entry.config.exec) {
      entry.desired_runid = r.actual_runid;
      entry.force_quit = false;
    }
    entry.adopted = !params_.observer;
  }
  if (params_.observer) {
    for (auto& entry : entries_) {
      if (entry.config.deputy == info.deputy_id && entry.reported) {
        entry.desired_runid = entry.reported->actual_runid;
        entry.force_quit = entry.reported->pid == 0;
      }
    }
  }
  SendOrders(info.deputy_id);
}

void Sheriff::SendAllOrders() {
  std::set<std::string> deputies;
  for (const auto& entry : entries_) deputies.insert(entry.config.deputy);
  for (const auto& deputy : deputies) SendOrders(deputy);
}

void Sheriff::SendOrders(const std::string& deputy_id) {
  if (params_.observer || !HeardDeputy(deputy_id)) return;
  orders_t orders{};
  orders.utime = NowUtime();
  orders.deputy_id = deputy_id;
  orders.sheriff_id = id_;
  for (const auto& entry : entries_) {
    if (entry.config.deputy != deputy_id) continue;
    procman_lcm::cmd_desired_t desired{};
    desired.cmd.command_id = entry.config.id;
    desired.cmd.exec_str = entry.config.exec;
    desired.cmd.group = entry.config.group;
    desired.cmd.auto_respawn = entry.config.auto_respawn;
    // Never 0: procman's deputy would take it literally (kill -0, then SIGKILL at once).
    desired.cmd.stop_signal =
        static_cast<int8_t>(entry.config.stop_signal > 0 ? entry.config.stop_signal : kDefaultStopSignal);
    desired.cmd.stop_time_allowed = static_cast<float>(
        entry.config.stop_time_allowed_s > 0 ? entry.config.stop_time_allowed_s : kDefaultStopTimeAllowedS);
    desired.desired_runid = entry.desired_runid;
    desired.force_quit = entry.force_quit;
    orders.cmds.push_back(std::move(desired));
  }
  if (orders.cmds.empty()) return;  // never stop commands another sheriff runs on a deputy we do not use
  orders.ncmds = static_cast<int32_t>(orders.cmds.size());
  std::vector<uint8_t> bytes(static_cast<size_t>(orders.getEncodedSize()));
  orders.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  if (params_.hmac_key) {
    procman_lcm::orders_sig_t sig{};
    sig.utime = orders.utime;
    sig.deputy_id = deputy_id;
    sig.orders_utime = orders.utime;
    auto deputy = deputies_.find(deputy_id);
    sig.deputy_session = deputy != deputies_.end() ? deputy->second.session : 0;
    const Hmac mac = SignOrders(*params_.hmac_key, sig.deputy_session, bytes.data(), bytes.size());
    std::copy(mac.begin(), mac.end(), sig.hmac);
    bus_.Publish(channels_.orders_sig, sig);
  }
  bus_.PublishRaw(channels_.orders, bytes.data(), bytes.size());
}

CommandView Sheriff::View(const Entry& entry) const {
  CommandView view;
  view.config = entry.config;
  view.desired_runid = entry.desired_runid;
  view.restarts = entry.restarts;
  if (!entry.reported || !HeardDeputy(entry.config.deputy)) return view;
  const auto& r = *entry.reported;
  view.pid = r.pid;
  view.actual_runid = r.actual_runid;
  view.exit_code = r.exit_code;
  view.cpu_usage = r.cpu_usage;
  view.mem_rss_bytes = r.mem_rss_bytes;
  view.mem_vsize_bytes = r.mem_vsize_bytes;
  const bool ended_badly = r.exit_code != 0;
  if (entry.force_quit) {
    view.state = r.pid != 0 ? CommandState::kStopping : CommandState::kStopped;
  } else if (r.actual_runid != entry.desired_runid) {
    view.state = CommandState::kStarting;
  } else if (r.pid != 0) {
    view.state = CommandState::kRunning;
  } else if (entry.config.auto_respawn) {
    view.state = CommandState::kRespawning;
  } else {
    view.state = ended_badly ? CommandState::kFailed : CommandState::kStopped;
  }
  return view;
}

std::vector<CommandView> Sheriff::Commands() const {
  std::vector<CommandView> views;
  for (const auto& entry : entries_) views.push_back(View(entry));
  return views;
}

CommandView Sheriff::Command(const std::string& id) const {
  for (const auto& entry : entries_) {
    if (entry.config.id == id) return View(entry);
  }
  throw std::invalid_argument("no command '" + id + "' in the process set");
}

// ---- scripts ------------------------------------------------------------

ScriptRunner::ScriptRunner(Sheriff& sheriff, const SheriffConfig& config, const std::string& script,
                           double wait_timeout_s)
    : sheriff_(sheriff), config_(config), wait_timeout_s_(wait_timeout_s) {
  auto it = config_.scripts.find(script);
  if (it == config_.scripts.end())
    throw std::invalid_argument("no script '" + script + "' in " + config_.source);
  stack_.push_back({&it->second, 0});
}

void ScriptRunner::Fail(const ScriptAction& action, const std::string& why) {
  error_ = config_.source + ":" + std::to_string(action.line) + ": " + why;
  done_ = true;
  waiting_.reset();
}

std::vector<CommandView> ScriptRunner::Targets(const ScriptAction& action) const {
  std::vector<CommandView> targets;
  for (const auto& view : sheriff_.Commands()) {
    const bool match =
        action.target == ScriptAction::Target::kEverything ||
        (action.target == ScriptAction::Target::kCommand && view.config.id == action.name) ||
        (action.target == ScriptAction::Target::kGroup && GroupContains(action.name, view.config.group));
    if (match) targets.push_back(view);
  }
  return targets;
}

bool ScriptRunner::Waiting() {
  const ScriptAction& action = *waiting_;
  const double now = MonotonicSeconds();
  if (action.kind == ScriptAction::Kind::kWaitMs) return now >= wait_until_s_;
  bool all = true;
  for (const auto& view : Targets(action)) {
    if (action.wait_status == "running") {
      if (view.state == CommandState::kFailed || view.state == CommandState::kStopped) {
        Fail(action, "cmd \"" + view.config.id + "\" " + StateName(view.state) + " (exit status " +
                         std::to_string(view.exit_code) + ") instead of running");
        return false;
      }
      all = all && view.state == CommandState::kRunning;
    } else {
      all = all && (view.state == CommandState::kStopped || view.state == CommandState::kFailed);
    }
  }
  if (all) return true;
  if (now >= wait_until_s_) {
    Fail(action, "timed out after " + std::to_string(static_cast<int>(wait_timeout_s_)) +
                     " s waiting for \"" + action.wait_status + "\"");
  }
  return false;
}

bool ScriptRunner::Step() {
  while (!done_) {
    if (waiting_) {
      if (!Waiting()) return done_;
      waiting_.reset();
    }
    if (stack_.empty()) {
      done_ = true;
      break;
    }
    Frame& frame = stack_.back();
    if (frame.next >= frame.script->actions.size()) {
      stack_.pop_back();
      continue;
    }
    const ScriptAction& action = frame.script->actions[frame.next++];
    using Kind = ScriptAction::Kind;
    using Target = ScriptAction::Target;
    try {
      switch (action.kind) {
        case Kind::kStart:
        case Kind::kStop:
        case Kind::kRestart: {
          const std::string group = action.target == Target::kEverything ? "" : action.name;
          if (action.target == Target::kCommand) {
            if (action.kind == Kind::kStart) sheriff_.StartCommand(action.name);
            if (action.kind == Kind::kStop) sheriff_.StopCommand(action.name);
            if (action.kind == Kind::kRestart) sheriff_.RestartCommand(action.name);
          } else {
            if (action.kind == Kind::kStart) sheriff_.StartGroup(group);
            if (action.kind == Kind::kStop) sheriff_.StopGroup(group);
            if (action.kind == Kind::kRestart) sheriff_.RestartGroup(group);
          }
          if (!action.wait_status.empty()) {
            waiting_ = action;
            wait_until_s_ = MonotonicSeconds() + wait_timeout_s_;
          }
          break;
        }
        case Kind::kWaitMs:
          waiting_ = action;
          wait_until_s_ = MonotonicSeconds() + action.wait_ms / 1000.0;
          break;
        case Kind::kWaitStatus:
          waiting_ = action;
          wait_until_s_ = MonotonicSeconds() + wait_timeout_s_;
          break;
        case Kind::kRunScript:
          stack_.push_back({&config_.scripts.at(action.name), 0});
          break;
      }
    } catch (const std::exception& e) {
      Fail(action, e.what());
    }
  }
  return done_;
}

std::string ScriptRunner::Describe() const {
  if (done_) return failed() ? "failed: " + error_ : "done";
  if (stack_.empty()) return "done";
  const Frame& frame = stack_.back();
  return "script \"" + frame.script->name + "\" step " + std::to_string(frame.next) + "/" +
         std::to_string(frame.script->actions.size()) + (waiting_ ? " (waiting)" : "");
}

}  // namespace frontel::procman
