#include "frontel/foxglove/websocket.h"

#include <openssl/sha.h>

#include <algorithm>
#include <cctype>
#include <stdexcept>

namespace frontel::foxglove {
namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return s.substr(b, e - b);
}

}  // namespace

std::string Base64Encode(const uint8_t* data, size_t size) {
  static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == size) {
    const uint32_t v = uint32_t{data[i]} << 16;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == size) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::string WebSocketAccept(const std::string& key) {
  const std::string text = key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11";
  unsigned char digest[SHA_DIGEST_LENGTH];
  SHA1(reinterpret_cast<const unsigned char*>(text.data()), text.size(), digest);
  return Base64Encode(digest, SHA_DIGEST_LENGTH);
}

std::string HttpRequest::Header(const std::string& lower_name) const {
  auto it = headers.find(lower_name);
  return it == headers.end() ? "" : it->second;
}

bool HttpRequest::HeaderHasToken(const std::string& lower_name, const std::string& token) const {
  const std::string value = Lower(Header(lower_name));
  size_t start = 0;
  while (start <= value.size()) {
    size_t comma = value.find(',', start);
    if (comma == std::string::npos) comma = value.size();
    if (Trim(value.substr(start, comma - start)) == Lower(token)) return true;
    start = comma + 1;
  }
  return false;
}

HttpRequest ParseHttpRequest(const std::string& head) {
  HttpRequest request;
  size_t line_end = head.find("\r\n");
  if (line_end == std::string::npos) throw std::invalid_argument("HTTP request: no request line");
  const std::string line = head.substr(0, line_end);
  const size_t sp1 = line.find(' ');
  const size_t sp2 = sp1 == std::string::npos ? std::string::npos : line.find(' ', sp1 + 1);
  if (sp2 == std::string::npos || line.compare(sp2 + 1, 5, "HTTP/") != 0) {
    throw std::invalid_argument("HTTP request: malformed request line '" + line.substr(0, 80) + "'");
  }
  request.method = line.substr(0, sp1);
  request.target = line.substr(sp1 + 1, sp2 - sp1 - 1);
  size_t pos = line_end + 2;
  while (pos < head.size()) {
    line_end = head.find("\r\n", pos);
    if (line_end == std::string::npos) line_end = head.size();
    const std::string header = head.substr(pos, line_end - pos);
    pos = line_end + 2;
    if (header.empty()) break;
    const size_t colon = header.find(':');
    if (colon == std::string::npos || colon == 0) {
      throw std::invalid_argument("HTTP request: malformed header '" + header.substr(0, 80) + "'");
    }
    request.headers[Lower(Trim(header.substr(0, colon)))] = Trim(header.substr(colon + 1));
  }
  return request;
}

namespace {

std::string FrameHeader(Opcode opcode, size_t size, bool masked, bool fin) {
  std::string h;
  h += static_cast<char>((fin ? 0x80 : 0x00) | static_cast<uint8_t>(opcode));
  const uint8_t mask_bit = masked ? 0x80 : 0x00;
  if (size < 126) {
    h += static_cast<char>(mask_bit | size);
  } else if (size <= 0xFFFF) {
    h += static_cast<char>(mask_bit | 126);
    h += static_cast<char>(size >> 8);
    h += static_cast<char>(size & 0xFF);
  } else {
    h += static_cast<char>(mask_bit | 127);
    for (int i = 7; i >= 0; --i) h += static_cast<char>((static_cast<uint64_t>(size) >> (8 * i)) & 0xFF);
  }
  return h;
}

}  // namespace

std::string EncodeFrame(Opcode opcode, const void* payload, size_t size) {
  std::string frame = FrameHeader(opcode, size, false, true);
  frame.append(static_cast<const char*>(payload), size);
  return frame;
}

std::string EncodeMaskedFrame(Opcode opcode, const std::string& payload, uint32_t mask, bool fin) {
  std::string frame = FrameHeader(opcode, payload.size(), true, fin);
  const uint8_t key[4] = {static_cast<uint8_t>(mask >> 24), static_cast<uint8_t>(mask >> 16),
                          static_cast<uint8_t>(mask >> 8), static_cast<uint8_t>(mask)};
  frame.append(reinterpret_cast<const char*>(key), 4);
  for (size_t i = 0; i < payload.size(); ++i) frame += static_cast<char>(payload[i] ^ key[i % 4]);
  return frame;
}

std::vector<FrameDecoder::Message> FrameDecoder::Feed(const uint8_t* data, size_t size) {
  buffer_.append(reinterpret_cast<const char*>(data), size);
  std::vector<Message> out;
  size_t pos = 0;
  for (;;) {
    const size_t avail = buffer_.size() - pos;
    if (avail < 2) break;
    const uint8_t b0 = static_cast<uint8_t>(buffer_[pos]);
    const uint8_t b1 = static_cast<uint8_t>(buffer_[pos + 1]);
    const bool fin = b0 & 0x80;
    if (b0 & 0x70)
      throw std::invalid_argument("WebSocket frame with reserved bits set (no extension agreed)");
    const uint8_t op = b0 & 0x0F;
    if (!(op <= 2 || (op >= 8 && op <= 10))) {
      throw std::invalid_argument("WebSocket frame with reserved opcode " + std::to_string(op));
    }
    if (!(b1 & 0x80)) throw std::invalid_argument("WebSocket client frame not masked (RFC 6455 §5.1)");
    uint64_t length = b1 & 0x7F;
    size_t header = 2;
    if (length == 126) {
      if (avail < 4) break;
      length =
          (uint64_t{static_cast<uint8_t>(buffer_[pos + 2])} << 8) | static_cast<uint8_t>(buffer_[pos + 3]);
      header = 4;
    } else if (length == 127) {
      if (avail < 10) break;
      length = 0;
      for (int i = 0; i < 8; ++i) length = (length << 8) | static_cast<uint8_t>(buffer_[pos + 2 + i]);
      header = 10;
    }
    const bool control = op >= 8;
    if (control && (length > 125 || !fin)) {
      throw std::invalid_argument("WebSocket control frame fragmented or over 125 bytes");
    }
    const size_t pending = control ? 0 : fragments_.size();
    if (length > max_message_bytes_ || pending + length > max_message_bytes_) {
      throw std::length_error("WebSocket message of " + std::to_string(pending + length) +
                              " bytes over the limit of " + std::to_string(max_message_bytes_));
    }
    if (avail < header + 4 + length) break;
    const uint8_t* key = reinterpret_cast<const uint8_t*>(buffer_.data() + pos + header);
    std::string payload(buffer_.data() + pos + header + 4, static_cast<size_t>(length));
    for (size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<char>(payload[i] ^ key[i % 4]);
    pos += header + 4 + static_cast<size_t>(length);
    if (control) {
      out.push_back({static_cast<Opcode>(op), std::move(payload)});
      continue;
    }
    if (op == 0) {
      if (!fragmented_)
        throw std::invalid_argument("WebSocket continuation frame without a message to continue");
      fragments_ += payload;
      if (fin) {
        out.push_back({*fragmented_, std::move(fragments_)});
        fragments_.clear();
        fragmented_.reset();
      }
    } else {
      if (fragmented_) throw std::invalid_argument("WebSocket data frame inside a fragmented message");
      if (fin) {
        out.push_back({static_cast<Opcode>(op), std::move(payload)});
      } else {
        fragmented_ = static_cast<Opcode>(op);
        fragments_ = std::move(payload);
      }
    }
  }
  buffer_.erase(0, pos);
  return out;
}

}  // namespace frontel::foxglove
