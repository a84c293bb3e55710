#pragma once
// LCM logs the tsdf tests write: events (log time, channel, encoded message)
// through lcm::LogFile, as lcm-logger writes them.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace frontel::tsdf {

struct Event {
  int64_t utime;
  std::string channel;
  std::vector<uint8_t> bytes;
};

template <class Msg>
Event Encoded(int64_t utime, const std::string& channel, const Msg& msg) {
  Event e{utime, channel, std::vector<uint8_t>(static_cast<size_t>(msg.getEncodedSize()))};
  msg.encode(e.bytes.data(), 0, static_cast<int>(e.bytes.size()));
  return e;
}

inline std::string WriteLog(const std::string& name, const std::vector<Event>& events) {
  const std::string path = testing::TempDir() + "/" + name + ".lcmlog";
  lcm::LogFile log(path, "w");
  EXPECT_TRUE(log.good()) << path;
  for (const Event& e : events) {
    lcm::LogEvent out{};
    out.timestamp = e.utime;
    out.channel = e.channel;
    out.datalen = static_cast<int32_t>(e.bytes.size());
    out.data = const_cast<uint8_t*>(e.bytes.data());
    EXPECT_EQ(log.writeEvent(&out), 0);
  }
  return path;
}

}  // namespace frontel::tsdf
