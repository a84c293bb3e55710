#pragma once
// Where the bridge's messages go: a live FoxgloveServer (ServerSink) or an
// MCAP file (McapSink). No LCM here.

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "frontel/foxglove/mcap_writer.h"
#include "frontel/foxglove/ws_server.h"

namespace frontel::foxglove {

class Sink {
 public:
  virtual ~Sink() = default;
  /// The channel of `topic` (created, with its schema, on first use).
  virtual int Channel(const std::string& topic, const std::string& schema_name,
                      const std::string& schema) = 0;
  /// Someone would read a keyless message on it now (a live client subscribed; always for a file).
  virtual bool Wanted(int channel) const = 0;
  /// log_time_ns: when it was recorded (MCAP log time, non-decreasing);
  /// time_ns: the message's own time (the WebSocket MessageData timestamp).
  /// key: latest-wins state (see FoxgloveServer::Publish); "" for a stream.
  virtual void Publish(int channel, uint64_t log_time_ns, uint64_t time_ns, const std::string& json,
                       const std::string& key) = 0;
};

class ServerSink : public Sink {
 public:
  explicit ServerSink(FoxgloveServer& server) : server_(server) {}
  int Channel(const std::string& topic, const std::string& schema_name, const std::string& schema) override;
  bool Wanted(int channel) const override;
  void Publish(int channel, uint64_t log_time_ns, uint64_t time_ns, const std::string& json,
               const std::string& key) override;

 private:
  FoxgloveServer& server_;
  std::map<std::string, int> channels_;
};

class McapSink : public Sink {
 public:
  explicit McapSink(McapWriter& writer) : writer_(writer) {}
  int Channel(const std::string& topic, const std::string& schema_name, const std::string& schema) override;
  bool Wanted(int) const override { return true; }
  /// Keys are ignored: a file keeps every version.
  void Publish(int channel, uint64_t log_time_ns, uint64_t time_ns, const std::string& json,
               const std::string& key) override;

 private:
  McapWriter& writer_;
  std::map<std::string, int> channels_;
  std::map<std::string, uint16_t> schemas_;  // by name + text
};

}  // namespace frontel::foxglove
