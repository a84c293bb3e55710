#pragma once
// RFC 6455 WebSocket pieces, without sockets: the opening handshake and the
// frame codec. WsServer (ws_server.h) puts them on TCP.

#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace frontel::foxglove {

/// Sec-WebSocket-Accept for a client's Sec-WebSocket-Key (RFC 6455 §4.2.2):
/// base64(SHA-1(key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11")).
std::string WebSocketAccept(const std::string& key);

std::string Base64Encode(const uint8_t* data, size_t size);
inline std::string Base64Encode(const std::string& s) {
  return Base64Encode(reinterpret_cast<const uint8_t*>(s.data()), s.size());
}

/// One HTTP/1.1 request head (request line and headers; no body).
struct HttpRequest {
  std::string method;
  std::string target;                          ///< e.g. "/", "/three.module.js?x"
  std::map<std::string, std::string> headers;  ///< names lower-cased, values trimmed
  std::string Header(const std::string& lower_name) const;
  /// Some comma-separated token of the header equals `token` (case-insensitive).
  bool HeaderHasToken(const std::string& lower_name, const std::string& token) const;
};

/// Parses a request head that ends with "\r\n\r\n"; throws
/// std::invalid_argument naming what is malformed.
HttpRequest ParseHttpRequest(const std::string& head);

enum class Opcode : uint8_t { kContinuation = 0, kText = 1, kBinary = 2, kClose = 8, kPing = 9, kPong = 10 };

/// A server-to-client frame (FIN set, unmasked).
std::string EncodeFrame(Opcode opcode, const void* payload, size_t size);
inline std::string EncodeFrame(Opcode opcode, const std::string& payload) {
  return EncodeFrame(opcode, payload.data(), payload.size());
}
/// A client-to-server frame (masked with `mask`), for tests and tools.
std::string EncodeMaskedFrame(Opcode opcode, const std::string& payload, uint32_t mask, bool fin = true);

/// Reassembles the client's frames into messages: unmasks, joins
/// fragments, passes control frames through between fragments.
class FrameDecoder {
 public:
  struct Message {
    Opcode opcode;        ///< kText, kBinary, kClose, kPing or kPong
    std::string payload;  ///< for kClose: the 2-byte code and reason, if any
  };

  /// max_message_bytes bounds one message (and so what a peer can make us buffer).
  explicit FrameDecoder(size_t max_message_bytes) : max_message_bytes_(max_message_bytes) {}

  /// Appends bytes; returns the messages completed. Throws
  /// std::invalid_argument (the connection must then be closed with 1002 or
  /// 1009) for an unmasked client frame, reserved bits or opcodes, a control
  /// frame over 125 bytes or fragmented, a continuation without a start, or
  /// a message over the limit (checked on the header, before buffering).
  std::vector<Message> Feed(const uint8_t* data, size_t size);

 private:
  size_t max_message_bytes_;
  std::string buffer_;
  std::optional<Opcode> fragmented_;  ///< opcode of the message being fragmented
  std::string fragments_;
};

}  // namespace frontel::foxglove
