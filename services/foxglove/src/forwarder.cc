#include "frontel/foxglove/forwarder.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <list>
#include <stdexcept>
#include <vector>

namespace frontel::foxglove {
namespace {

struct Pair {
  int a = -1, b = -1;  // tcp, unix
  std::string a_to_b, b_to_a;
  bool closed = false;
};

constexpr size_t kMaxPendingBytes =
    8 * 1024 * 1024;  // per direction: stop reading a side the other cannot take

bool Pump(int from, int to, std::string& pending) {
  if (pending.size() > kMaxPendingBytes) return true;
  char buf[65536];
  const ssize_t n = ::recv(from, buf, sizeof buf, MSG_DONTWAIT);
  if (n == 0) return false;
  if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK;
  pending.append(buf, static_cast<size_t>(n));
  (void)to;
  return true;
}

bool Flush(int to, std::string& pending) {
  while (!pending.empty()) {
    const ssize_t n = ::send(to, pending.data(), pending.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK;
    pending.erase(0, static_cast<size_t>(n));
  }
  return true;
}

}  // namespace

long ForwardTcpToUnix(const std::string& host, int port, const std::string& unix_socket,
                      const std::function<bool()>& stop) {
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) {
    throw std::runtime_error("forward: host '" + host + "' is not an IPv4 address");
  }
  sockaddr_un un{};
  un.sun_family = AF_UNIX;
  if (unix_socket.size() >= sizeof un.sun_path)
    throw std::runtime_error("forward: unix socket path too long");
  std::memcpy(un.sun_path, unix_socket.c_str(), unix_socket.size() + 1);
  const int listen_fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int one = 1;
  ::setsockopt(listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(listen_fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(listen_fd, 16) != 0) {
    const std::string why = std::strerror(errno);
    ::close(listen_fd);
    throw std::runtime_error("forward: cannot listen on " + host + ":" + std::to_string(port) + ": " + why);
  }
  long forwarded = 0;
  std::list<Pair> pairs;
  while (!stop()) {
    std::vector<pollfd> fds{{listen_fd, POLLIN, 0}};
    for (const Pair& p : pairs) {
      fds.push_back({p.a, static_cast<short>(POLLIN | (p.b_to_a.empty() ? 0 : POLLOUT)), 0});
      fds.push_back({p.b, static_cast<short>(POLLIN | (p.a_to_b.empty() ? 0 : POLLOUT)), 0});
    }
    if (::poll(fds.data(), fds.size(), 100) <= 0) continue;
    if (fds[0].revents & POLLIN) {
      const int a = ::accept(listen_fd, nullptr, nullptr);
      if (a >= 0) {
        const int b = ::socket(AF_UNIX, SOCK_STREAM, 0);
        if (b < 0 || ::connect(b, reinterpret_cast<sockaddr*>(&un), sizeof un) != 0) {
          ::close(a);
          if (b >= 0) ::close(b);
        } else {
          pairs.push_back({a, b, "", "", false});
          ++forwarded;
        }
      }
    }
    for (auto it = pairs.begin(); it != pairs.end();) {
      Pair& p = *it;
      bool ok = Pump(p.a, p.b, p.a_to_b) && Pump(p.b, p.a, p.b_to_a);
      ok = ok && Flush(p.b, p.a_to_b) && Flush(p.a, p.b_to_a);
      if (!ok) {
        Flush(p.a, p.b_to_a);  // what the bridge said last (a close frame)
        ::close(p.a);
        ::close(p.b);
        it = pairs.erase(it);
      } else {
        ++it;
      }
    }
  }
  for (const Pair& p : pairs) {
    ::close(p.a);
    ::close(p.b);
  }
  ::close(listen_fd);
  return forwarded;
}

}  // namespace frontel::foxglove
