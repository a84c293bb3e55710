#pragma once
// A server of the Foxglove WebSocket protocol (subprotocol
// foxglove.websocket.v1: serverInfo, advertise, subscribe/unsubscribe, binary
// MessageData frames: opcode 0x01, u32 subscription id, u64 ns timestamp,
// payload), on plain TCP with our RFC 6455 codec (websocket.h), plus plain
// HTTP GETs of a few static files (the built-in page). No LCM here.
//
// Single-threaded: the owner calls Poll() from its loop (the bus adapter
// after each SpinOnce). Nothing blocks: sockets are non-blocking.
//
// Falling behind: Publish() with a key replaces whatever the client has not
// been sent yet under the same (channel, key), so a slow client gets the
// latest state of each key (a map block, the POIs), never a growing queue;
// keyless messages (transforms, images, logs) are dropped for a client
// whose unsent bytes exceed max_client_pending_bytes, and counted. Keyed
// messages are also retained: a client subscribing later is sent the latest
// one of every key of that channel first.

#include <cstdint>
#include <functional>
#include <list>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "frontel/common/config_checks.h"
#include "frontel/foxglove/websocket.h"

namespace frontel::foxglove {

struct ServerParams {
  std::string host = "127.0.0.1";  ///< address to bind: localhost unless configured
  int port = 8765;                 ///< 0 = any free port (tests)
  int max_clients = 16;
  int max_client_pending_bytes = 16 * 1024 * 1024;  ///< keyless messages beyond this are dropped per client
  int max_incoming_message_bytes = 1024 * 1024;     ///< largest client message (subscribe lists)
  /// Also listen on this Unix socket ("" = none): reachable from outside a
  /// private network namespace (`frontel-foxglove forward`, `./frontel demo --view`).
  std::string unix_socket;

  template <class V>
  void Visit(V& v) {
    v("host", host, "address the WebSocket/HTTP server binds (127.0.0.1: this host only)",
      config::NonEmpty());
    v("port", port, "TCP port of the WebSocket/HTTP server (0: any free port)",
      config::InRange<int>(0, 65535));
    v("max_clients", max_clients, "connections served at once", config::InRange<int>(1, 1024));
    v("max_client_pending_bytes", max_client_pending_bytes,
      "unsent bytes per client beyond which keyless messages are dropped for it", config::Positive<int>());
    v("max_incoming_message_bytes", max_incoming_message_bytes,
      "largest message accepted from a client, bytes", config::InRange<int>(1024, 64 * 1024 * 1024));
    v("unix_socket", unix_socket, "also serve on this Unix socket (\"\": none; mode 0600)");
  }
};

struct ChannelInfo {
  std::string topic;
  std::string encoding = "json";
  std::string schema_name;
  std::string schema;  ///< JSON Schema text for encoding json
  std::string schema_encoding = "jsonschema";
};

struct ServerStats {
  int64_t connections = 0;        ///< WebSocket connections accepted in all
  int64_t http_requests = 0;      ///< plain HTTP requests answered
  int64_t messages_sent = 0;      ///< MessageData frames queued to clients
  int64_t messages_replaced = 0;  ///< unsent keyed messages replaced by a newer one
  int64_t messages_dropped = 0;   ///< keyless messages dropped for slow clients
  int64_t protocol_errors = 0;    ///< bad client input (connection closed or status sent)
  std::string last_error;
};

/// A static file the server answers GET for.
struct StaticFile {
  std::string path;          ///< file on disk
  std::string content_type;  ///< e.g. "text/html; charset=utf-8"
};

class FoxgloveServer {
 public:
  using ChannelId = uint32_t;

  /// Binds and listens; throws std::runtime_error naming host:port on failure.
  FoxgloveServer(const ServerParams& params, std::string name);
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  /// The port bound (the configured one, or the one the system chose for 0).
  int port() const { return port_; }
  const ServerStats& stats() const { return stats_; }
  size_t num_clients() const { return clients_.size(); }

  /// Serves GET `url_path` (e.g. "/", "/three.min.js") from a file.
  void AddStaticFile(const std::string& url_path, StaticFile file);

  /// Advertises a channel (to the connected clients now, to later ones on connect).
  ChannelId AddChannel(const ChannelInfo& info);
  bool HasSubscribers(ChannelId channel) const;

  /// Sends `payload` to every subscriber of `channel`, stamped time_ns. A
  /// non-empty key makes it the retained latest message of that key.
  void Publish(ChannelId channel, uint64_t time_ns, const std::string& payload, const std::string& key = "");
  /// Forgets every retained message of `channel` (the next subscriber starts empty).
  void ClearRetained(ChannelId channel);

  /// Accepts, reads and writes whatever is ready, waiting up to timeout_ms.
  void Poll(int timeout_ms);

  /// Called when a client subscribes to a channel, before that client is
  /// sent the channel's retained messages: a state built only while someone
  /// watches (the map) can be rebuilt here, with ClearRetained and Publish.
  std::function<void(ChannelId)> on_subscribe;

 private:
  struct Client;
  void Accept(int listen_fd);
  void Read(Client& c);
  void Write(Client& c);
  void OnHttp(Client& c, const HttpRequest& request);
  void OnText(Client& c, const std::string& text);
  void Queue(Client& c, uint32_t subscription, ChannelId channel, uint64_t time_ns,
             const std::string& payload, const std::string& key);
  void SendControl(Client& c, const std::string& frame);
  void Fail(Client& c, uint16_t code, const std::string& why);
  std::string AdvertiseJson(const std::vector<ChannelId>& ids) const;

  ServerParams params_;
  std::string name_;
  int listen_fd_ = -1;
  int unix_fd_ = -1;
  int port_ = 0;
  ServerStats stats_;
  std::map<std::string, StaticFile> files_;
  std::map<ChannelId, ChannelInfo> channels_;
  ChannelId next_channel_ = 1;
  /// channel -> key -> (time_ns, payload)
  std::map<ChannelId, std::map<std::string, std::pair<uint64_t, std::string>>> retained_;
  std::list<std::unique_ptr<Client>> clients_;
};

}  // namespace frontel::foxglove
