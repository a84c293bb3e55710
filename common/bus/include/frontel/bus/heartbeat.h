#pragma once
// The 1 Hz HEARTBEAT every process publishes: who it is, its state, the bus
// guard's counters and its own counters, so lcm-spy and the sheriff show
// health at a glance.

#include <cstdint>
#include <map>
#include <string>

#include "frontel/bus/bus.h"
#include "frontel/heartbeat_t.hpp"

namespace frontel {

/// "process@host:pid": unique on the bus.
std::string DefaultInstanceId(const std::string& process);

class Heartbeat {
 public:
  /// Publishes on `channel` every period_s from bus timers, the first at once.
  Heartbeat(Bus& bus, std::string channel, std::string process, double period_s);
  ~Heartbeat();
  Heartbeat(const Heartbeat&) = delete;
  Heartbeat& operator=(const Heartbeat&) = delete;

  const std::string& instance() const { return instance_; }
  void SetInstance(std::string instance) { instance_ = std::move(instance); }

  /// One of heartbeat_t::STATE_*; a change is published at once.
  void SetState(int8_t state);
  int8_t state() const { return state_; }

  /// A process-specific counter, reported in every heartbeat.
  void SetCounter(const std::string& name, int64_t value) { counters_[name] = value; }

  heartbeat_t Make() const;
  void PublishNow();

 private:
  Bus& bus_;
  std::string channel_;
  std::string process_;
  std::string instance_;
  int8_t state_ = heartbeat_t::STATE_STARTING;
  int64_t start_utime_;
  std::map<std::string, int64_t> counters_;
  Bus::TimerId timer_;
};

}  // namespace frontel
