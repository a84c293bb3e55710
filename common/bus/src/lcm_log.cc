#include "frontel/bus/lcm_log.h"

#include <fstream>
#include <stdexcept>

namespace frontel {
namespace {

constexpr uint32_t kSyncWord = 0xEDA1DA01;
constexpr int64_t kHeaderBytes = 4 + 8 + 8 + 4 + 4;  // sync, eventnum, timestamp, channel and data lengths

uint32_t BigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

}  // namespace

int64_t CountWholeLogEvents(const std::string& path, std::string* problem) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error("cannot read the log " + path);
  const int64_t size = static_cast<int64_t>(in.tellg());
  in.seekg(0);
  int64_t events = 0, offset = 0;
  const auto stop = [&](const std::string& why) {
    if (problem) *problem = path + ": event " + std::to_string(events) + " at byte " + std::to_string(offset) + ": " + why;
    return events;
  };
  if (problem) problem->clear();
  while (offset < size) {
    if (size - offset < kHeaderBytes) return stop("truncated header");
    unsigned char header[kHeaderBytes];
    in.seekg(offset);
    if (!in.read(reinterpret_cast<char*>(header), kHeaderBytes)) return stop("cannot read the header");
    if (BigEndian32(header) != kSyncWord) return stop("no sync word");
    const int32_t channel_bytes = static_cast<int32_t>(BigEndian32(header + 20));
    const int32_t data_bytes = static_cast<int32_t>(BigEndian32(header + 24));
    if (channel_bytes < 1 || channel_bytes > kMaxLogChannelBytes) {
      return stop("channel length " + std::to_string(channel_bytes) + " not in [1, " +
                  std::to_string(kMaxLogChannelBytes) + "]");
    }
    if (data_bytes < 0) return stop("negative data length " + std::to_string(data_bytes));
    const int64_t left = size - offset - kHeaderBytes;
    if (int64_t{channel_bytes} + data_bytes > left) {
      return stop("claims " + std::to_string(channel_bytes) + " + " + std::to_string(data_bytes) +
                  " bytes, " + std::to_string(left) + " left in the file");
    }
    offset += kHeaderBytes + channel_bytes + data_bytes;
    ++events;
  }
  return events;
}

}  // namespace frontel
