#pragma once
// The 1 Hz HEARTBEAT every process publishes: who it is, its state, the bus
// guard's counters and its own counters, so lcm-spy and the sheriff show
// health at a glance.

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "frontel/bus/bus.h"
#include "frontel/heartbeat_t.hpp"

namespace frontel {

/// "process@host:pid": unique on the bus.
std::string DefaultInstanceId(const std::string& process);

class Heartbeat {
 public:
  /// Where a source puts its counters: put(name, value).
  using CounterSink = std::function<void(const std::string& name, int64_t value)>;
  using CounterSource = std::function<void(const CounterSink& put)>;

  /// Removes its source from the heartbeat when destroyed: hold it as the
  /// last member of the component whose fields the source reads.
  class CounterRegistration {
   public:
    CounterRegistration() = default;
    CounterRegistration(Heartbeat* heartbeat, int64_t id) : heartbeat_(heartbeat), id_(id) {}
    CounterRegistration(CounterRegistration&& other) noexcept { *this = std::move(other); }
    CounterRegistration& operator=(CounterRegistration&& other) noexcept;
    CounterRegistration(const CounterRegistration&) = delete;
    CounterRegistration& operator=(const CounterRegistration&) = delete;
    ~CounterRegistration();

   private:
    Heartbeat* heartbeat_ = nullptr;
    int64_t id_ = 0;
  };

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

  /// The one way a process's own counters reach the heartbeat: `source` is
  /// read at every beat (and by Make), so a component keeps its counters as
  /// plain fields, nothing copies them in by hand, and none goes stale
  /// between updates. A name put by two sources keeps the later one.
  [[nodiscard]] CounterRegistration AddCounters(CounterSource source);

  heartbeat_t Make() const;
  void PublishNow();

 private:
  Bus& bus_;
  std::string channel_;
  std::string process_;
  std::string instance_;
  int8_t state_ = heartbeat_t::STATE_STARTING;
  int64_t start_utime_;
  std::map<int64_t, CounterSource> sources_;  ///< by registration, in order
  int64_t next_source_ = 1;
  Bus::TimerId timer_;
};

}  // namespace frontel
