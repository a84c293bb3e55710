#pragma once
// Forwards TCP connections on host:port to a Unix socket, byte for byte: how
// a browser outside a private network namespace reaches a bridge inside it
// (the bridge's server.unix_socket; `frontel-foxglove forward`). No LCM here.

#include <functional>
#include <string>

namespace frontel::foxglove {

/// Listens on host:port (throws std::runtime_error naming it if it cannot)
/// and forwards each connection to unix_socket until stop() returns true
/// (checked at least every 100 ms). A connection whose Unix side cannot be
/// reached is closed. Returns the connections forwarded.
long ForwardTcpToUnix(const std::string& host, int port, const std::string& unix_socket,
                      const std::function<bool()>& stop);

}  // namespace frontel::foxglove
