#include "frontel/foxglove/ws_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace frontel::foxglove {

namespace {

constexpr char kSubprotocol[] = "foxglove.websocket.v1";
constexpr size_t kMaxHttpHead = 16 * 1024;
constexpr size_t kWriteBatchBytes = 1024 * 1024;  // frames moved from the queue to the socket buffer at once

void SetNonBlocking(int fd) {
  const int flags = fcntl(fd, F_GETFL, 0);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) {
    throw std::runtime_error(std::string("fcntl(O_NONBLOCK): ") + std::strerror(errno));
  }
}

std::string HttpResponse(const std::string& status, const std::string& content_type,
                         const std::string& body) {
  std::ostringstream out;
  out << "HTTP/1.1 " << status << "\r\nContent-Type: " << content_type
      << "\r\nContent-Length: " << body.size() << "\r\nCache-Control: no-cache\r\nConnection: close\r\n\r\n"
      << body;
  return out.str();
}

}  // namespace

struct FoxgloveServer::Client {
  struct Pending {
    ChannelId channel;
    std::string key;
    std::string frame;
  };
  int fd = -1;
  bool websocket = false;
  bool closing = false;  // close after the output is written
  std::string head;      // HTTP request head being read
  std::unique_ptr<FrameDecoder> decoder;
  std::string out;  // bytes for the socket
  std::list<Pending> pending;
  std::map<std::pair<ChannelId, std::string>, std::list<Pending>::iterator> pending_by_key;
  size_t pending_bytes = 0;
  std::map<uint32_t, ChannelId> subscriptions;  // subscription id -> channel
};

FoxgloveServer::FoxgloveServer(const ServerParams& params, std::string name)
    : params_(params), name_(std::move(name)) {
  const std::string where = params_.host + ":" + std::to_string(params_.port);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(params_.port));
  if (inet_pton(AF_INET, params_.host.c_str(), &addr.sin_addr) != 1) {
    throw std::runtime_error("foxglove server: host '" + params_.host + "' is not an IPv4 address");
  }
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  if (listen_fd_ < 0)
    throw std::runtime_error("foxglove server: socket: " + std::string(std::strerror(errno)));
  const int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(listen_fd_, 16) != 0) {
    const std::string why = std::strerror(errno);
    ::close(listen_fd_);
    throw std::runtime_error("foxglove server: cannot listen on " + where + ": " + why);
  }
  SetNonBlocking(listen_fd_);
  socklen_t len = sizeof addr;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  if (!params_.unix_socket.empty()) {
    sockaddr_un un{};
    un.sun_family = AF_UNIX;
    if (params_.unix_socket.size() >= sizeof un.sun_path) {
      ::close(listen_fd_);
      throw std::runtime_error("foxglove server: unix socket path too long: " + params_.unix_socket);
    }
    std::memcpy(un.sun_path, params_.unix_socket.c_str(), params_.unix_socket.size() + 1);
    ::unlink(params_.unix_socket.c_str());  // a stale socket of an earlier run
    unix_fd_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
    if (unix_fd_ < 0 || ::bind(unix_fd_, reinterpret_cast<sockaddr*>(&un), sizeof un) != 0 ||
        ::listen(unix_fd_, 16) != 0) {
      const std::string why = std::strerror(errno);
      ::close(listen_fd_);
      if (unix_fd_ >= 0) ::close(unix_fd_);
      throw std::runtime_error("foxglove server: cannot listen on " + params_.unix_socket + ": " + why);
    }
    ::chmod(params_.unix_socket.c_str(), 0600);  // this user only
    SetNonBlocking(unix_fd_);
  }
}

FoxgloveServer::~FoxgloveServer() {
  for (auto& c : clients_) ::close(c->fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (unix_fd_ >= 0) {
    ::close(unix_fd_);
    ::unlink(params_.unix_socket.c_str());
  }
}

void FoxgloveServer::AddStaticFile(const std::string& url_path, StaticFile file) {
  files_[url_path] = std::move(file);
}

std::string FoxgloveServer::AdvertiseJson(const std::vector<ChannelId>& ids) const {
  nlohmann::json channels = nlohmann::json::array();
  for (ChannelId id : ids) {
    const ChannelInfo& info = channels_.at(id);
    channels.push_back({{"id", id},
                        {"topic", info.topic},
                        {"encoding", info.encoding},
                        {"schemaName", info.schema_name},
                        {"schema", info.schema},
                        {"schemaEncoding", info.schema_encoding}});
  }
  return nlohmann::json{{"op", "advertise"}, {"channels", channels}}.dump();
}

FoxgloveServer::ChannelId FoxgloveServer::AddChannel(const ChannelInfo& info) {
  const ChannelId id = next_channel_++;
  channels_[id] = info;
  const std::string frame = EncodeFrame(Opcode::kText, AdvertiseJson({id}));
  for (auto& c : clients_) {
    if (c->websocket && !c->closing) SendControl(*c, frame);
  }
  return id;
}

bool FoxgloveServer::HasSubscribers(ChannelId channel) const {
  for (const auto& c : clients_) {
    for (const auto& [sub, ch] : c->subscriptions) {
      if (ch == channel) return true;
    }
  }
  return false;
}

void FoxgloveServer::Publish(ChannelId channel, uint64_t time_ns, const std::string& payload,
                             const std::string& key) {
  if (!key.empty()) retained_[channel][key] = {time_ns, payload};
  for (auto& c : clients_) {
    if (!c->websocket || c->closing) continue;
    for (const auto& [sub, ch] : c->subscriptions) {
      if (ch == channel) Queue(*c, sub, channel, time_ns, payload, key);
    }
  }
}

void FoxgloveServer::ClearRetained(ChannelId channel) { retained_.erase(channel); }

void FoxgloveServer::Queue(Client& c, uint32_t subscription, ChannelId channel, uint64_t time_ns,
                           const std::string& payload, const std::string& key) {
  std::string frame_payload(13 + payload.size(), '\0');
  frame_payload[0] = 0x01;
  for (int i = 0; i < 4; ++i) frame_payload[1 + i] = static_cast<char>((subscription >> (8 * i)) & 0xFF);
  for (int i = 0; i < 8; ++i) frame_payload[5 + i] = static_cast<char>((time_ns >> (8 * i)) & 0xFF);
  std::memcpy(frame_payload.data() + 13, payload.data(), payload.size());
  std::string frame = EncodeFrame(Opcode::kBinary, frame_payload);
  ++stats_.messages_sent;
  if (!key.empty()) {
    auto it = c.pending_by_key.find({channel, key});
    if (it != c.pending_by_key.end()) {
      c.pending_bytes -= it->second->frame.size();
      c.pending_bytes += frame.size();
      it->second->frame = std::move(frame);  // keeps its place in the queue: the latest state, sent once
      ++stats_.messages_replaced;
      return;
    }
  } else if (c.pending_bytes + c.out.size() > static_cast<size_t>(params_.max_client_pending_bytes)) {
    ++stats_.messages_dropped;
    return;
  }
  c.pending_bytes += frame.size();
  c.pending.push_back({channel, key, std::move(frame)});
  if (!key.empty()) c.pending_by_key[{channel, key}] = std::prev(c.pending.end());
}

void FoxgloveServer::SendControl(Client& c, const std::string& frame) { c.out += frame; }

void FoxgloveServer::Fail(Client& c, uint16_t code, const std::string& why) {
  ++stats_.protocol_errors;
  stats_.last_error = why;
  if (c.websocket) {
    std::string payload;
    payload += static_cast<char>(code >> 8);
    payload += static_cast<char>(code & 0xFF);
    payload += why.substr(0, 120);
    c.out += EncodeFrame(Opcode::kClose, payload);
  }
  c.closing = true;
}

void FoxgloveServer::Accept(int listen_fd) {
  for (;;) {
    const int fd = ::accept(listen_fd, nullptr, nullptr);
    if (fd < 0) return;
    if (clients_.size() >= static_cast<size_t>(params_.max_clients)) {
      const std::string busy = HttpResponse("503 Service Unavailable", "text/plain", "too many clients\n");
      (void)!::write(fd, busy.data(), busy.size());
      ::close(fd);
      stats_.last_error = "refused a connection: max_clients reached";
      continue;
    }
    SetNonBlocking(fd);
    const int one = 1;
    if (listen_fd == listen_fd_) ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    auto c = std::make_unique<Client>();
    c->fd = fd;
    clients_.push_back(std::move(c));
  }
}

void FoxgloveServer::OnHttp(Client& c, const HttpRequest& request) {
  if (request.method != "GET") {
    c.out += HttpResponse("405 Method Not Allowed", "text/plain", "only GET\n");
    c.closing = true;
    return;
  }
  if (request.HeaderHasToken("upgrade", "websocket")) {
    const std::string key = request.Header("sec-websocket-key");
    if (key.empty() || request.Header("sec-websocket-version") != "13") {
      ++stats_.protocol_errors;
      c.out += HttpResponse("400 Bad Request", "text/plain",
                            "WebSocket upgrade needs Sec-WebSocket-Key and version 13\n");
      c.closing = true;
      return;
    }
    if (!request.HeaderHasToken("sec-websocket-protocol", kSubprotocol)) {
      ++stats_.protocol_errors;
      c.out += HttpResponse("400 Bad Request", "text/plain",
                            std::string("this server speaks the subprotocol ") + kSubprotocol + " only\n");
      c.closing = true;
      return;
    }
    c.out +=
        std::string("HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n") +
        "Sec-WebSocket-Accept: " + WebSocketAccept(key) + "\r\nSec-WebSocket-Protocol: " + kSubprotocol +
        "\r\n\r\n";
    c.websocket = true;
    c.decoder = std::make_unique<FrameDecoder>(static_cast<size_t>(params_.max_incoming_message_bytes));
    ++stats_.connections;
    const nlohmann::json info = {{"op", "serverInfo"},
                                 {"name", name_},
                                 {"capabilities", nlohmann::json::array()},
                                 {"supportedEncodings", nlohmann::json::array({"json"})},
                                 {"metadata", nlohmann::json::object()},
                                 {"sessionId", std::to_string(::getpid())}};
    c.out += EncodeFrame(Opcode::kText, info.dump());
    std::vector<ChannelId> ids;
    for (const auto& [id, ch] : channels_) ids.push_back(id);
    c.out += EncodeFrame(Opcode::kText, AdvertiseJson(ids));
    return;
  }
  ++stats_.http_requests;
  std::string path = request.target.substr(0, request.target.find('?'));
  auto it = files_.find(path);
  if (it == files_.end()) {
    c.out += HttpResponse("404 Not Found", "text/plain", "no " + path.substr(0, 200) + " here\n");
  } else {
    std::ifstream in(it->second.path, std::ios::binary);
    std::stringstream body;
    body << in.rdbuf();
    if (!in) {
      c.out +=
          HttpResponse("500 Internal Server Error", "text/plain", "cannot read " + it->second.path + "\n");
      stats_.last_error = "cannot read " + it->second.path;
    } else {
      c.out += HttpResponse("200 OK", it->second.content_type, body.str());
    }
  }
  c.closing = true;
}

void FoxgloveServer::OnText(Client& c, const std::string& text) {
  auto status = [&](int level, const std::string& message) {
    ++stats_.protocol_errors;
    stats_.last_error = message;
    c.out += EncodeFrame(Opcode::kText,
                         nlohmann::json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  };
  nlohmann::json msg;
  try {
    msg = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    status(2, std::string("message is not JSON: ") + e.what());
    return;
  }
  if (!msg.is_object() || !msg.contains("op") || !msg["op"].is_string()) {
    status(2, "message without a string 'op'");
    return;
  }
  const std::string op = msg["op"];
  try {
    if (op == "subscribe") {
      for (const auto& s : msg.at("subscriptions")) {
        const uint32_t sub = s.at("id").get<uint32_t>();
        const ChannelId channel = s.at("channelId").get<ChannelId>();
        if (!channels_.count(channel)) {
          status(1, "subscribe: no channel " + std::to_string(channel));
          continue;
        }
        if (c.subscriptions.count(sub)) {
          status(1, "subscribe: subscription id " + std::to_string(sub) + " is in use");
          continue;
        }
        if (on_subscribe) on_subscribe(channel);
        c.subscriptions[sub] = channel;
        auto r = retained_.find(channel);
        if (r != retained_.end()) {
          for (const auto& [key, value] : r->second) Queue(c, sub, channel, value.first, value.second, key);
        }
      }
    } else if (op == "unsubscribe") {
      for (const auto& id : msg.at("subscriptionIds")) {
        const uint32_t sub = id.get<uint32_t>();
        auto it = c.subscriptions.find(sub);
        if (it == c.subscriptions.end()) continue;
        c.subscriptions.erase(it);
      }
    } else {
      status(1, "op '" + op.substr(0, 40) + "' is not supported by this server (capabilities: none)");
    }
  } catch (const std::exception& e) {
    status(2, "bad " + op + " message: " + e.what());
  }
}

void FoxgloveServer::Read(Client& c) {
  uint8_t buffer[65536];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buffer, sizeof buffer, 0);
    if (n == 0) {
      c.closing = true;
      c.out.clear();
      c.pending.clear();
      return;
    }
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK) {
        c.closing = true;
        c.out.clear();
        c.pending.clear();
      }
      return;
    }
    if (c.closing) continue;
    if (!c.websocket) {
      c.head.append(reinterpret_cast<const char*>(buffer), static_cast<size_t>(n));
      const size_t end = c.head.find("\r\n\r\n");
      if (end == std::string::npos) {
        if (c.head.size() > kMaxHttpHead) {
          ++stats_.protocol_errors;
          c.out +=
              HttpResponse("431 Request Header Fields Too Large", "text/plain", "request head too large\n");
          c.closing = true;
        }
        continue;
      }
      HttpRequest request;
      try {
        request = ParseHttpRequest(c.head.substr(0, end + 4));
      } catch (const std::exception& e) {
        ++stats_.protocol_errors;
        stats_.last_error = e.what();
        c.out += HttpResponse("400 Bad Request", "text/plain", std::string(e.what()) + "\n");
        c.closing = true;
        continue;
      }
      const std::string rest = c.head.substr(end + 4);
      c.head.clear();
      OnHttp(c, request);
      if (!c.websocket || rest.empty()) continue;
      std::memcpy(buffer, rest.data(), std::min(rest.size(), sizeof buffer));
      // A client may send its first frame with the handshake: decode it below.
      std::vector<FrameDecoder::Message> messages;
      try {
        messages = c.decoder->Feed(reinterpret_cast<const uint8_t*>(rest.data()), rest.size());
      } catch (const std::length_error& e) {
        Fail(c, 1009, e.what());
        continue;
      } catch (const std::exception& e) {
        Fail(c, 1002, e.what());
        continue;
      }
      for (auto& m : messages) {
        if (m.opcode == Opcode::kText) OnText(c, m.payload);
      }
      continue;
    }
    std::vector<FrameDecoder::Message> messages;
    try {
      messages = c.decoder->Feed(buffer, static_cast<size_t>(n));
    } catch (const std::length_error& e) {
      Fail(c, 1009, e.what());
      continue;
    } catch (const std::exception& e) {
      Fail(c, 1002, e.what());
      continue;
    }
    for (auto& m : messages) {
      switch (m.opcode) {
        case Opcode::kText:
          OnText(c, m.payload);
          break;
        case Opcode::kBinary:
          ++stats_.protocol_errors;
          c.out += EncodeFrame(
              Opcode::kText, nlohmann::json{{"op", "status"},
                                            {"level", 1},
                                            {"message", "client publishing is not supported by this server"}}
                                 .dump());
          break;
        case Opcode::kPing:
          c.out += EncodeFrame(Opcode::kPong, m.payload);
          break;
        case Opcode::kClose:
          c.out += EncodeFrame(Opcode::kClose, m.payload.substr(0, 2));
          c.closing = true;
          break;
        default:
          break;
      }
    }
  }
}

void FoxgloveServer::Write(Client& c) {
  for (;;) {
    while (c.out.size() < kWriteBatchBytes && !c.pending.empty() && !c.closing) {
      Client::Pending& p = c.pending.front();
      c.out += p.frame;
      c.pending_bytes -= p.frame.size();
      if (!p.key.empty()) c.pending_by_key.erase({p.channel, p.key});
      c.pending.pop_front();
    }
    if (c.out.empty()) return;
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL);
    if (n <= 0) {
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        c.closing = true;
        c.out.clear();
        c.pending.clear();
      }
      return;
    }
    c.out.erase(0, static_cast<size_t>(n));
  }
}

void FoxgloveServer::Poll(int timeout_ms) {
  std::vector<pollfd> fds;
  fds.push_back({listen_fd_, POLLIN, 0});
  fds.push_back({unix_fd_, POLLIN, 0});  // -1 (no unix socket) is ignored by poll
  for (auto& c : clients_) {
    short events = POLLIN;
    if (!c->out.empty() || !c->pending.empty()) events |= POLLOUT;
    fds.push_back({c->fd, events, 0});
  }
  if (::poll(fds.data(), fds.size(), timeout_ms) <= 0) return;
  if (fds[0].revents & POLLIN) Accept(listen_fd_);
  if (fds[1].revents & POLLIN) Accept(unix_fd_);
  size_t i = 2;
  for (auto it = clients_.begin(); it != clients_.end() && i < fds.size(); ++i) {
    Client& c = **it;
    if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) Read(c);
    Write(c);
    const bool done = c.closing && c.out.empty();
    if (done) {
      ::close(c.fd);
      it = clients_.erase(it);
    } else {
      ++it;
    }
  }
}

}  // namespace frontel::foxglove
