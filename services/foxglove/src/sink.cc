#include "frontel/foxglove/sink.h"

namespace frontel::foxglove {

int ServerSink::Channel(const std::string& topic, const std::string& schema_name, const std::string& schema) {
  auto it = channels_.find(topic);
  if (it != channels_.end()) return it->second;
  ChannelInfo info;
  info.topic = topic;
  info.schema_name = schema_name;
  info.schema = schema;
  const int id = static_cast<int>(server_.AddChannel(info));
  channels_[topic] = id;
  return id;
}

bool ServerSink::Wanted(int channel) const { return server_.HasSubscribers(static_cast<uint32_t>(channel)); }

void ServerSink::Publish(int channel, uint64_t, uint64_t time_ns, const std::string& json,
                         const std::string& key) {
  server_.Publish(static_cast<uint32_t>(channel), time_ns, json, key);
}

int McapSink::Channel(const std::string& topic, const std::string& schema_name, const std::string& schema) {
  auto it = channels_.find(topic);
  if (it != channels_.end()) return it->second;
  const std::string schema_key = schema_name + '\n' + schema;
  auto s = schemas_.find(schema_key);
  const uint16_t schema_id =
      s != schemas_.end() ? s->second
                          : (schemas_[schema_key] = writer_.AddSchema(schema_name, "jsonschema", schema));
  const int id = writer_.AddChannel(schema_id, topic, "json");
  channels_[topic] = id;
  return id;
}

void McapSink::Publish(int channel, uint64_t log_time_ns, uint64_t, const std::string& json,
                       const std::string&) {
  writer_.Write(static_cast<uint16_t>(channel), log_time_ns, json);
}

}  // namespace frontel::foxglove
