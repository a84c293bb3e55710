#include "frontel/bus/heartbeat.h"

#include <unistd.h>

#include <climits>

#include "frontel/common/log.h"
#include "frontel/common/time.h"

namespace frontel {
namespace {

std::string HostName() {
  char name[HOST_NAME_MAX + 1] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) return "unknown-host";
  return name;
}

}  // namespace

std::string DefaultInstanceId(const std::string& process) {
  return process + "@" + HostName() + ":" + std::to_string(getpid());
}

Heartbeat::Heartbeat(Bus& bus, std::string channel, std::string process, double period_s)
    : bus_(bus),
      channel_(std::move(channel)),
      process_(std::move(process)),
      instance_(DefaultInstanceId(process_)),
      start_utime_(NowUtime()) {
  timer_ = bus_.AddTimer(
      period_s, [this] { PublishNow(); }, 0.0);
}

Heartbeat::~Heartbeat() { bus_.CancelTimer(timer_); }

Heartbeat::CounterRegistration& Heartbeat::CounterRegistration::operator=(CounterRegistration&& other) noexcept {
  if (this != &other) {
    if (heartbeat_ != nullptr) heartbeat_->sources_.erase(id_);
    heartbeat_ = other.heartbeat_;
    id_ = other.id_;
    other.heartbeat_ = nullptr;
  }
  return *this;
}

Heartbeat::CounterRegistration::~CounterRegistration() {
  if (heartbeat_ != nullptr) heartbeat_->sources_.erase(id_);
}

Heartbeat::CounterRegistration Heartbeat::AddCounters(CounterSource source) {
  const int64_t id = next_source_++;
  sources_.emplace(id, std::move(source));
  return CounterRegistration(this, id);
}

void Heartbeat::SetState(int8_t state) {
  if (state == state_) return;
  state_ = state;
  try {
    PublishNow();
  } catch (const std::exception& e) {
    FRONTEL_LOG(Warn) << "heartbeat not published: " << e.what();
  }
}

heartbeat_t Heartbeat::Make() const {
  const BusCounters& c = bus_.counters();
  heartbeat_t msg{};
  msg.utime = NowUtime();
  msg.process = process_;
  msg.instance = instance_;
  msg.host = HostName();
  msg.pid = static_cast<int32_t>(getpid());
  msg.state = state_;
  msg.uptime_us = msg.utime - start_utime_;
  msg.msgs_received = c.received;
  msg.msgs_published = c.published;
  msg.msgs_bad = c.bad;
  msg.msgs_dropped = c.dropped;
  msg.handler_errors = c.handler_errors;
  msg.last_error = c.last_error;
  std::map<std::string, int64_t> counters;
  const CounterSink put = [&counters](const std::string& name, int64_t value) { counters[name] = value; };
  for (const auto& [id, source] : sources_) source(put);
  msg.num_counters = static_cast<int32_t>(counters.size());
  for (const auto& [name, value] : counters) {
    msg.counter_names.push_back(name);
    msg.counter_values.push_back(value);
  }
  return msg;
}

void Heartbeat::PublishNow() { bus_.Publish(channel_, Make()); }

}  // namespace frontel
