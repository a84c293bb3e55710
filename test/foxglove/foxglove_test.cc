// frontel-foxglove's pieces without the bus: the RFC 6455 handshake and
// frame codec (the RFC's known answers), the server over loopback TCP
// (handshake, serverInfo/advertise, subscribe, latest-wins for a client that
// does not read, dropping of keyless messages, HTTP files, bad frames), the
// MCAP writer (CRC32 known answer, the file's structure read back), the
// presentation, and the generic JSON of LCM messages.

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <thread>

#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"
#include "frontel/foxglove/forwarder.h"
#include "frontel/foxglove/mcap_writer.h"
#include "frontel/foxglove/scene.h"
#include "frontel/foxglove/schemas.h"
#include "frontel/foxglove/websocket.h"
#include "frontel/foxglove/ws_server.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/wire/wire_check.h"
#include "services/foxglove/service/lcm_json.h"

namespace frontel::foxglove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(WebSocket, AcceptKeyIsTheRfcExample) {
  // RFC 6455 §1.3.
  EXPECT_EQ(WebSocketAccept("dGhlIHNhbXBsZSBub25jZQ=="), "s3pPLMBiTxaQ9kYGzzhZRbK+xOo=");
}

TEST(WebSocket, Base64KnownAnswers) {
  // RFC 4648 §10.
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
}

TEST(WebSocket, ServerFrameHeaders) {
  // RFC 6455 §5.7: an unmasked text "Hello" is 0x81 0x05 'H' 'e' 'l' 'l' 'o'.
  EXPECT_EQ(EncodeFrame(Opcode::kText, "Hello"), std::string("\x81\x05Hello", 7));
  const std::string medium = EncodeFrame(Opcode::kBinary, std::string(256, 'x'));
  EXPECT_EQ(medium.substr(0, 4), std::string("\x82\x7e\x01\x00", 4));  // 16-bit length
  const std::string large = EncodeFrame(Opcode::kBinary, std::string(65536, 'x'));
  EXPECT_EQ(large.substr(0, 10),
            std::string("\x82\x7f\x00\x00\x00\x00\x00\x01\x00\x00", 10));  // 64-bit length
}

TEST(WebSocket, DecoderUnmasksJoinsFragmentsAndPassesControlFrames) {
  // RFC 6455 §5.7: a masked "Hello" with key 0x37fa213d.
  const std::string hello("\x81\x85\x37\xfa\x21\x3d\x7f\x9f\x4d\x51\x58", 11);
  EXPECT_EQ(EncodeMaskedFrame(Opcode::kText, "Hello", 0x37fa213d), hello);
  FrameDecoder decoder(1024);
  auto messages = decoder.Feed(reinterpret_cast<const uint8_t*>(hello.data()), 3);  // a partial frame first
  EXPECT_TRUE(messages.empty());
  messages = decoder.Feed(reinterpret_cast<const uint8_t*>(hello.data()) + 3, hello.size() - 3);
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_EQ(messages[0].opcode, Opcode::kText);
  EXPECT_EQ(messages[0].payload, "Hello");

  const std::string stream = EncodeMaskedFrame(Opcode::kText, "Hel", 1, false) +
                             EncodeMaskedFrame(Opcode::kPing, "p", 2) +
                             EncodeMaskedFrame(Opcode::kContinuation, "lo", 3, true);
  messages = decoder.Feed(reinterpret_cast<const uint8_t*>(stream.data()), stream.size());
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_EQ(messages[0].opcode, Opcode::kPing);
  EXPECT_EQ(messages[1].payload, "Hello");
}

TEST(WebSocket, DecoderRefusesBadFramesBeforeBuffering) {
  {
    FrameDecoder decoder(1024);
    const std::string unmasked = EncodeFrame(Opcode::kText, "hi");
    EXPECT_THROW(decoder.Feed(reinterpret_cast<const uint8_t*>(unmasked.data()), unmasked.size()),
                 std::invalid_argument);
  }
  {
    // A header claiming 2^40 bytes is refused on its 14 bytes alone.
    FrameDecoder decoder(1 << 20);
    const std::string huge("\x82\xff\x00\x00\x01\x00\x00\x00\x00\x00\x01\x02\x03\x04", 14);
    EXPECT_THROW(decoder.Feed(reinterpret_cast<const uint8_t*>(huge.data()), huge.size()), std::length_error);
  }
  {
    FrameDecoder decoder(1024);
    const std::string continuation = EncodeMaskedFrame(Opcode::kContinuation, "x", 5);
    EXPECT_THROW(decoder.Feed(reinterpret_cast<const uint8_t*>(continuation.data()), continuation.size()),
                 std::invalid_argument);
  }
  {
    FrameDecoder decoder(1024);
    const std::string reserved = EncodeMaskedFrame(static_cast<Opcode>(3), "x", 5);
    EXPECT_THROW(decoder.Feed(reinterpret_cast<const uint8_t*>(reserved.data()), reserved.size()),
                 std::invalid_argument);
  }
}

TEST(WebSocket, HttpRequestHead) {
  const HttpRequest r = ParseHttpRequest(
      "GET /x?y HTTP/1.1\r\nHost: a\r\nConnection: keep-alive, Upgrade\r\nSec-WebSocket-Protocol: a, "
      "foxglove.websocket.v1\r\n\r\n");
  EXPECT_EQ(r.method, "GET");
  EXPECT_EQ(r.target, "/x?y");
  EXPECT_TRUE(r.HeaderHasToken("connection", "upgrade"));
  EXPECT_TRUE(r.HeaderHasToken("sec-websocket-protocol", "foxglove.websocket.v1"));
  EXPECT_THROW(ParseHttpRequest("nonsense\r\n\r\n"), std::invalid_argument);
}

// A blocking loopback client of FoxgloveServer, pumping the server while it waits.
class TestClient {
 public:
  /// port: where to connect (default the server's own); retried for 2 s.
  explicit TestClient(FoxgloveServer& server, int port = 0) : server_(server) {
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port ? port : server.port()));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    bool connected = false;
    for (int i = 0; i < 200 && !connected; ++i) {
      fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
      connected = ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
      if (!connected) {
        ::close(fd_);
        ::usleep(10000);
      }
    }
    EXPECT_TRUE(connected);
  }
  ~TestClient() { ::close(fd_); }
  void Send(const std::string& bytes) {
    ASSERT_EQ(::send(fd_, bytes.data(), bytes.size(), 0), ssize_t(bytes.size()));
  }
  /// Reads until `enough` says the bytes suffice (or 5 s pass).
  bool ReadUntil(const std::function<bool(const std::string&)>& enough) {
    for (int i = 0; i < 500 && !enough(in_); ++i) {
      server_.Poll(0);
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 10) > 0) {
        char buf[65536];
        const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
        if (n <= 0) return enough(in_);
        in_.append(buf, static_cast<size_t>(n));
      }
    }
    return enough(in_);
  }
  std::string& in() { return in_; }
  /// Server frames (unmasked) at the start of in(); removes the head and them.
  std::vector<std::pair<int, std::string>> Frames() {
    std::vector<std::pair<int, std::string>> frames;
    size_t pos = 0;
    if (in_.compare(0, 9, "HTTP/1.1 ") == 0) {
      const size_t end = in_.find("\r\n\r\n");
      if (end == std::string::npos) return frames;
      pos = end + 4;
    }
    while (in_.size() - pos >= 2) {
      const uint8_t b0 = in_[pos], b1 = in_[pos + 1];
      uint64_t len = b1 & 0x7f;
      size_t h = 2;
      if (len == 126) {
        if (in_.size() - pos < 4) break;
        len = (uint64_t(uint8_t(in_[pos + 2])) << 8) | uint8_t(in_[pos + 3]);
        h = 4;
      } else if (len == 127) {
        if (in_.size() - pos < 10) break;
        len = 0;
        for (int i = 0; i < 8; ++i) len = (len << 8) | uint8_t(in_[pos + 2 + i]);
        h = 10;
      }
      if (in_.size() - pos < h + len) break;
      frames.push_back({b0 & 0x0f, in_.substr(pos + h, len)});
      pos += h + len;
    }
    in_.erase(0, pos);
    return frames;
  }
  void Handshake() {
    Send(
        "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n");
  }

 private:
  FoxgloveServer& server_;
  int fd_ = -1;
  std::string in_;
};

ServerParams LoopbackParams() {
  ServerParams p;
  p.port = 0;
  p.max_client_pending_bytes = 64 * 1024;
  return p;
}

size_t CountFrames(const std::string& in) {
  // 101 head + serverInfo + advertise, then message frames: count binary frames.
  size_t n = 0, pos = in.find("\r\n\r\n");
  pos = pos == std::string::npos ? 0 : pos + 4;
  while (in.size() - pos >= 2) {
    uint64_t len = uint8_t(in[pos + 1]) & 0x7f;
    size_t h = 2;
    if (len == 126) {
      if (in.size() - pos < 4) break;
      len = (uint64_t(uint8_t(in[pos + 2])) << 8) | uint8_t(in[pos + 3]);
      h = 4;
    }
    if (in.size() - pos < h + len) break;
    n += (uint8_t(in[pos]) & 0x0f) == 2;
    pos += h + len;
  }
  return n;
}

TEST(FoxgloveServer, HandshakeServerInfoAdvertiseAndSubscribe) {
  FoxgloveServer server(LoopbackParams(), "test-server");
  ChannelInfo info;
  info.topic = "/a";
  info.schema_name = "foxglove.Log";
  info.schema = FoxgloveSchema("foxglove.Log");
  const auto channel = server.AddChannel(info);
  TestClient client(server);
  client.Handshake();
  ASSERT_TRUE(
      client.ReadUntil([](const std::string& in) { return in.find("\"advertise\"") != std::string::npos; }));
  EXPECT_EQ(client.in().rfind("HTTP/1.1 101 Switching Protocols", 0), 0u);
  EXPECT_NE(client.in().find("Sec-WebSocket-Accept: s3pPLMBiTxaQ9kYGzzhZRbK+xOo=\r\n"), std::string::npos);
  EXPECT_NE(client.in().find("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"), std::string::npos);
  auto frames = client.Frames();
  ASSERT_EQ(frames.size(), 2u);
  const json server_info = json::parse(frames[0].second), advertise = json::parse(frames[1].second);
  EXPECT_EQ(server_info["op"], "serverInfo");
  EXPECT_EQ(server_info["name"], "test-server");
  EXPECT_EQ(advertise["channels"][0]["topic"], "/a");
  EXPECT_EQ(advertise["channels"][0]["schemaEncoding"], "jsonschema");

  client.Send(EncodeMaskedFrame(
      Opcode::kText,
      R"({"op":"subscribe","subscriptions":[{"id":9,"channelId":)" + std::to_string(channel) + "}]}",
      0x01020304));
  for (int i = 0; i < 20; ++i) server.Poll(1);
  EXPECT_TRUE(server.HasSubscribers(channel));
  server.Publish(channel, 1234567890123ull, "{\"x\":1}");
  ASSERT_TRUE(client.ReadUntil([](const std::string& in) { return in.size() >= 2 + 13 + 7; }));
  frames = client.Frames();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].first, 2);
  const std::string& m = frames[0].second;
  ASSERT_EQ(m.size(), 13u + 7u);
  EXPECT_EQ(uint8_t(m[0]), 0x01);  // MessageData
  uint32_t sub = 0;
  uint64_t t = 0;
  for (int i = 3; i >= 0; --i) sub = (sub << 8) | uint8_t(m[1 + i]);
  for (int i = 7; i >= 0; --i) t = (t << 8) | uint8_t(m[5 + i]);
  EXPECT_EQ(sub, 9u);
  EXPECT_EQ(t, 1234567890123ull);
  EXPECT_EQ(m.substr(13), "{\"x\":1}");

  // An unknown op gets a status warning, and the connection stays.
  client.Send(EncodeMaskedFrame(Opcode::kText, R"({"op":"getParameters","parameterNames":[]})", 7));
  ASSERT_TRUE(
      client.ReadUntil([](const std::string& in) { return in.find("\"status\"") != std::string::npos; }));
  EXPECT_EQ(server.num_clients(), 1u);
}

TEST(FoxgloveServer, ASlowClientGetsTheLatestStateNotAQueue) {
  FoxgloveServer server(LoopbackParams(), "test-server");
  ChannelInfo info;
  info.topic = "/state";
  info.schema_name = "x";
  info.schema = "{}";
  const auto channel = server.AddChannel(info);
  TestClient client(server);
  client.Handshake();
  ASSERT_TRUE(
      client.ReadUntil([](const std::string& in) { return in.find("\"advertise\"") != std::string::npos; }));
  client.Frames();
  client.Send(
      EncodeMaskedFrame(Opcode::kText, R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})", 5));
  for (int i = 0; i < 20; ++i) server.Poll(1);
  ASSERT_TRUE(server.HasSubscribers(channel));
  // 1000 versions of two keys while the server is not polled (the client
  // cannot be written to): two frames wait, each the newest of its key.
  for (int v = 0; v < 1000; ++v) {
    server.Publish(channel, v, "{\"a\":" + std::to_string(v) + "}", "a");
    server.Publish(channel, v, "{\"b\":" + std::to_string(v) + "}", "b");
  }
  EXPECT_EQ(server.stats().messages_replaced, 2 * 999);
  // Keyless messages beyond max_client_pending_bytes (64 KiB) are dropped.
  const std::string big(10000, 'x');
  for (int i = 0; i < 20; ++i) server.Publish(channel, 1, "\"" + big + "\"");
  EXPECT_GT(server.stats().messages_dropped, 0);
  EXPECT_LT(server.stats().messages_dropped, 20);
  const int64_t kept = 20 - server.stats().messages_dropped;
  ASSERT_TRUE(client.ReadUntil([&](const std::string& in) { return CountFrames(in) >= size_t(2 + kept); }));
  auto frames = client.Frames();
  ASSERT_EQ(frames.size(), size_t(2 + kept));
  EXPECT_EQ(frames[0].second.substr(13), "{\"a\":999}");
  EXPECT_EQ(frames[1].second.substr(13), "{\"b\":999}");

  // A client subscribing later is sent the retained latest of each key first.
  TestClient late(server);
  late.Handshake();
  ASSERT_TRUE(
      late.ReadUntil([](const std::string& in) { return in.find("\"advertise\"") != std::string::npos; }));
  late.Frames();
  late.Send(
      EncodeMaskedFrame(Opcode::kText, R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":1}]})", 6));
  ASSERT_TRUE(late.ReadUntil([](const std::string& in) { return CountFrames(in) >= 2; }));
  frames = late.Frames();
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].second.substr(13), "{\"a\":999}");
}

TEST(FoxgloveServer, RefusesBadClientsAndServesFiles) {
  const fs::path dir = fs::temp_directory_path() / ("foxglove_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  { std::ofstream(dir / "index.html") << "<html>frontel</html>"; }
  FoxgloveServer server(LoopbackParams(), "test-server");
  server.AddStaticFile("/", {(dir / "index.html").string(), "text/html"});
  {
    TestClient client(server);
    client.Send("GET /?v=1 HTTP/1.1\r\nHost: x\r\n\r\n");
    ASSERT_TRUE(
        client.ReadUntil([](const std::string& in) { return in.find("</html>") != std::string::npos; }));
    EXPECT_EQ(client.in().rfind("HTTP/1.1 200 OK", 0), 0u);
  }
  {
    TestClient client(server);
    client.Send("GET /nothing HTTP/1.1\r\n\r\n");
    ASSERT_TRUE(
        client.ReadUntil([](const std::string& in) { return in.find("\r\n\r\n") != std::string::npos; }));
    EXPECT_EQ(client.in().rfind("HTTP/1.1 404", 0), 0u);
  }
  {
    TestClient client(server);  // another subprotocol
    client.Send(
        "GET / HTTP/1.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: a2V5\r\n"
        "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: chat\r\n\r\n");
    ASSERT_TRUE(
        client.ReadUntil([](const std::string& in) { return in.find("\r\n\r\n") != std::string::npos; }));
    EXPECT_EQ(client.in().rfind("HTTP/1.1 400", 0), 0u);
  }
  {
    TestClient client(server);  // an unmasked frame: closed with 1002
    client.Handshake();
    ASSERT_TRUE(client.ReadUntil(
        [](const std::string& in) { return in.find("\"advertise\"") != std::string::npos; }));
    client.Frames();
    client.Send(EncodeFrame(Opcode::kText, "{}"));
    ASSERT_TRUE(client.ReadUntil([](const std::string& in) { return in.size() >= 4; }));
    const auto frames = client.Frames();
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].first, 8);
    EXPECT_EQ(frames[0].second.substr(0, 2), std::string("\x03\xea", 2));  // 1002
    for (int i = 0; i < 20; ++i) server.Poll(1);
  }
  EXPECT_GE(server.stats().protocol_errors, 2);
  fs::remove_all(dir);
}

TEST(Forwarder, ReachesTheServerThroughItsUnixSocket) {
  // How ./frontel demo --view reaches a bridge inside a network namespace.
  const std::string socket_path =
      (fs::temp_directory_path() / ("foxglove_test_" + std::to_string(::getpid()) + ".sock")).string();
  ServerParams params = LoopbackParams();
  params.unix_socket = socket_path;
  FoxgloveServer server(params, "behind-a-socket");
  EXPECT_EQ(fs::status(socket_path).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  int port = 0;
  {
    // A free loopback port for the forwarder.
    const int probe = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(probe, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    socklen_t len = sizeof addr;
    ::getsockname(probe, reinterpret_cast<sockaddr*>(&addr), &len);
    port = ntohs(addr.sin_port);
    ::close(probe);
  }
  std::atomic<bool> stop{false};
  long forwarded = 0;
  std::thread forwarder(
      [&] { forwarded = ForwardTcpToUnix("127.0.0.1", port, socket_path, [&] { return stop.load(); }); });
  {
    TestClient client(server, port);
    client.Handshake();
    ASSERT_TRUE(client.ReadUntil(
        [](const std::string& in) { return in.find("\"advertise\"") != std::string::npos; }));
    EXPECT_EQ(client.in().rfind("HTTP/1.1 101 Switching Protocols", 0), 0u);
    const auto frames = client.Frames();
    ASSERT_GE(frames.size(), 1u);
    EXPECT_EQ(json::parse(frames[0].second)["name"], "behind-a-socket");
  }
  stop = true;
  forwarder.join();
  EXPECT_EQ(forwarded, 1);
}

TEST(Mcap, Crc32KnownAnswer) {
  EXPECT_EQ(Crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(Crc32("6789", 4, Crc32("12345", 5)), 0xCBF43926u);  // continued
}

uint64_t Le(const std::string& s, size_t pos, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | uint8_t(s[pos + i]);
  return v;
}

TEST(Mcap, FileStructureReadsBack) {
  const std::string path =
      (fs::temp_directory_path() / ("foxglove_test_" + std::to_string(::getpid()) + ".mcap")).string();
  {
    McapWriter writer(path, 200);  // small chunks: several of them
    const uint16_t schema = writer.AddSchema("foxglove.Log", "jsonschema", FoxgloveSchema("foxglove.Log"));
    const uint16_t a = writer.AddChannel(schema, "/a", "json"), b = writer.AddChannel(schema, "/b", "json");
    for (int i = 0; i < 10; ++i) writer.Write(i % 3 ? a : b, 1000 + i, "{\"i\":" + std::to_string(i) + "}");
    EXPECT_THROW(writer.Write(a, 5, "{}"), std::invalid_argument);  // time going back
    writer.Close();
    EXPECT_EQ(writer.stats().messages, 10u);
    EXPECT_GT(writer.stats().chunks, 1u);
  }
  std::ifstream in(path, std::ios::binary);
  const std::string f((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(f.size(), 16u + 29u);
  EXPECT_EQ(f.substr(0, 8), magic);
  EXPECT_EQ(f.substr(f.size() - 8), magic);
  const size_t footer = f.size() - 8 - 29;
  EXPECT_EQ(uint8_t(f[footer]), 0x02);
  const uint64_t summary_start = Le(f, footer + 9, 8), summary_offset_start = Le(f, footer + 17, 8);
  EXPECT_EQ(Le(f, footer + 25, 4), Crc32(f.data() + summary_start, footer + 25 - summary_start));
  // Walk the data section: chunks with their CRC, message indexes after each.
  size_t pos = 8;
  int chunks = 0, indexes = 0;
  bool data_end = false;
  while (pos < summary_start) {
    const uint8_t op = f[pos];
    const uint64_t len = Le(f, pos + 1, 8);
    if (op == 0x06) {
      ++chunks;
      const uint64_t size = Le(f, pos + 9 + 16, 8);
      const uint32_t crc = static_cast<uint32_t>(Le(f, pos + 9 + 24, 4));
      const size_t records = pos + 9 + 28 + 4 + 8;  // compression "" then the records' length
      EXPECT_EQ(Le(f, pos + 9 + 28, 4), 0u);
      EXPECT_EQ(crc, Crc32(f.data() + records, size));
    } else if (op == 0x07) {
      ++indexes;
    } else if (op == 0x0F) {
      data_end = true;
      EXPECT_EQ(Le(f, pos + 9, 4), Crc32(f.data(), pos));
    }
    pos += 9 + len;
  }
  EXPECT_EQ(pos, summary_start);
  EXPECT_TRUE(data_end);
  EXPECT_GT(chunks, 1);
  EXPECT_GE(indexes, chunks);
  // The summary offsets name groups of schema, channel, chunk index, statistics.
  std::vector<int> groups;
  for (pos = summary_offset_start; pos < footer; pos += 9 + Le(f, pos + 1, 8)) {
    EXPECT_EQ(uint8_t(f[pos]), 0x0E);
    groups.push_back(uint8_t(f[pos + 9]));
  }
  EXPECT_EQ(groups, (std::vector<int>{0x03, 0x04, 0x08, 0x0B}));
  fs::remove(path);
}

TEST(Scene, DiskTriangleHasTheDiskAreaInItsPlane) {
  Disk d;
  d.position_W = {1, 2, 3};
  d.normal_W = Eigen::Vector3f(1, 1, 0).normalized();
  d.radius_m = 0.01f;
  const auto t = DiskTriangle(d);
  const float area = 0.5f * (t[1] - t[0]).cross(t[2] - t[0]).norm();
  EXPECT_NEAR(area, M_PI * 0.01 * 0.01, 1e-8);
  for (const auto& p : t) EXPECT_NEAR((p - d.position_W).dot(d.normal_W), 0.0f, 1e-6f);
  EXPECT_NEAR(((t[0] + t[1] + t[2]) / 3 - d.position_W).norm(), 0.0f, 1e-6f);
}

TEST(Scene, GainColoursRunBlueToRed) {
  const Rgba lo = GainColor(0, 0, 1), hi = GainColor(1, 0, 1), mid = GainColor(0.5, 0, 1);
  EXPECT_EQ(lo.b, 1.0);
  EXPECT_EQ(hi.r, 1.0);
  EXPECT_EQ(mid.g, 1.0);
}

TEST(LcmJson, EveryFieldOfAMessageByItsFingerprint) {
  EXPECT_GE(NumLcmTypes(), 29u + 9u);  // both packages
  heartbeat_t h{};
  h.utime = 123;
  h.process = "frontel-x";
  h.state = heartbeat_t::STATE_DEGRADED;
  h.num_counters = 1;
  h.counter_names = {"n"};
  h.counter_values = {-5};
  std::vector<uint8_t> bytes(static_cast<size_t>(h.getEncodedSize()));
  h.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  const LcmJsonType* type = FindLcmType(bytes.data(), bytes.size());
  ASSERT_NE(type, nullptr);
  EXPECT_EQ(type->name, "frontel.heartbeat_t");
  json j;
  std::string why;
  ASSERT_TRUE(type->to_json(bytes.data(), bytes.size(), &j, &why)) << why;
  EXPECT_EQ(j["utime"], 123);
  EXPECT_EQ(j["state"], 4);  // an int8_t as a number
  EXPECT_EQ(j["counter_values"][0], -5);
  const json schema = json::parse(type->schema);
  EXPECT_EQ(schema["title"], "frontel.heartbeat_t");
  EXPECT_EQ(schema["properties"].size(), j.size());
  EXPECT_EQ(schema["properties"]["counter_names"]["items"]["type"], "string");

  depth_image_t image{};
  image.data_size = 3;
  image.data = {'f', 'o', 'o'};
  image.depth_unit_m = std::numeric_limits<float>::quiet_NaN();
  bytes.resize(static_cast<size_t>(image.getEncodedSize()));
  image.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  ASSERT_TRUE(FindLcmType(bytes.data(), bytes.size())->to_json(bytes.data(), bytes.size(), &j, &why)) << why;
  EXPECT_EQ(j["data"], "Zm9v");              // a byte array as base64
  EXPECT_TRUE(j["depth_unit_m"].is_null());  // JSON has no NaN
  EXPECT_EQ(j["intrinsics"]["width"], 0);    // nested types as objects

  // A hostile size is refused by the type's bounded check, before decoding.
  std::vector<uint8_t> hostile = bytes;
  const size_t data_size_at = bytes.size() - 3 - 4;
  hostile[data_size_at] = 0x7f;
  hostile[data_size_at + 1] = hostile[data_size_at + 2] = hostile[data_size_at + 3] = 0xff;
  EXPECT_FALSE(
      FindLcmType(hostile.data(), hostile.size())->to_json(hostile.data(), hostile.size(), &j, &why));
  EXPECT_NE(why.find("data"), std::string::npos) << why;
  // LCM's boolean (an int8_t in C++) as JSON true/false, as its schema says.
  frontel::depth_frame_t frame{};
  frame.arm_at_rest = 1;
  bytes.resize(static_cast<size_t>(frame.getEncodedSize()));
  frame.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  ASSERT_TRUE(FindLcmType(bytes.data(), bytes.size())->to_json(bytes.data(), bytes.size(), &j, &why)) << why;
  EXPECT_TRUE(j["arm_at_rest"].is_boolean());
  EXPECT_EQ(j["arm_at_rest"], true);
  EXPECT_EQ(json::parse(FindLcmType(bytes.data(), bytes.size())->schema)["properties"]["arm_at_rest"]["type"],
            "boolean");
  const uint8_t unknown[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  EXPECT_EQ(FindLcmType(unknown, 8), nullptr);
  EXPECT_EQ(FindLcmType(unknown, 4), nullptr);
}

}  // namespace
}  // namespace frontel::foxglove
