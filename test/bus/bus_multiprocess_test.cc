// Several processes on the real UDP multicast bus, inside the private
// network namespace of `frontel isolated`: frontel-bustool echo answers our
// probes (with retries and chunked payloads), its heartbeat is seen, and
// lcm-logger records a run that lcm::LogFile reads back unchanged.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <csignal>
#include <filesystem>
#include <map>
#include <thread>
#include <chrono>

#include "frontel/bus/bus.h"
#include "frontel/bus/chunking.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/request.h"
#include "frontel/bus_probe_t.hpp"
#include "frontel/common/hash.h"
#include "frontel/common/system_config.h"
#include "frontel/heartbeat_t.hpp"
#include "support/test_support.h"

namespace frontel {
namespace {

SystemConfig System() { return SystemConfig::LoadFile(test::SourceDir() + "/config/system.yaml"); }

std::string Bustool() { return test::BinaryDir() + "/bin/frontel-bustool"; }

bus_probe_t Probe(size_t size, uint8_t fill) {
  bus_probe_t p{};
  p.utime = p.request_utime = NowUtime();
  p.request_id = NewRequestId();
  p.sender = "bus_multiprocess_test";
  p.kind = bus_probe_t::KIND_REQUEST;
  p.data.assign(size, fill);
  for (size_t i = 0; i < size; ++i) p.data[i] = static_cast<uint8_t>(fill + i * 31);
  p.data_size = static_cast<int32_t>(size);
  p.data_checksum = static_cast<int64_t>(Fnv1a64(p.data.data(), p.data.size()));
  return p;
}

TEST(BusMultiProcess, EchoProcessAnswersProbesAndChunkedPayloads) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const SystemConfig system = System();
  ASSERT_EQ(system.EffectiveLcmUrl().rfind("udpm://", 0), 0u) << "this test is about the UDP bus";
  Bus bus(system.EffectiveLcmUrl());

  std::map<std::string, heartbeat_t> beats;
  bus.Subscribe<heartbeat_t>(system.channels.heartbeat,
                             [&](const heartbeat_t& m, const MessageInfo&) { beats[m.process] = m; });
  test::ChildProcess echo({Bustool(), "echo", "--for", "60"});
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return beats.count("frontel-bustool") && beats["frontel-bustool"].state == heartbeat_t::STATE_READY;
      },
      10.0))
      << "no READY heartbeat from frontel-bustool echo";
  EXPECT_EQ(beats["frontel-bustool"].pid, echo.pid());

  for (int i = 0; i < 20; ++i) {
    const bus_probe_t request = Probe(1000, static_cast<uint8_t>(i));
    const auto result = Call<bus_probe_t>(bus, system.channels.bus_probe, request,
                                          system.channels.bus_probe_reply, RetryPolicy{1.0, 3});
    ASSERT_TRUE(result.reply) << "probe " << i << " unanswered after " << result.attempts << " attempts";
    EXPECT_EQ(result.reply->data_checksum, request.data_checksum);
    EXPECT_EQ(result.reply->kind, bus_probe_t::KIND_REPLY);
  }

  // 3 MB: twelve chunks under the 256 KB chunk limit, reassembled by the other process.
  const bus_probe_t large = Probe(3'000'000, 7);
  ChunkedPublisher publisher(bus, "bus_multiprocess_test", system.bus.chunk_size_bytes);
  std::optional<bus_probe_t> reply;
  bus.Subscribe<bus_probe_t>(system.channels.bus_probe_reply, [&](const bus_probe_t& m, const MessageInfo&) {
    if (m.request_id == large.request_id) reply = m;
  });
  for (int attempt = 0; attempt < 3 && !reply; ++attempt) {
    EXPECT_EQ(publisher.Publish(system.channels.bus_probe_large, large), 12);
    bus.SpinUntil([&] { return reply.has_value(); }, 2.0);
  }
  ASSERT_TRUE(reply) << "chunked payload unanswered";
  EXPECT_EQ(reply->data_checksum, large.data_checksum);

  echo.Signal(SIGTERM);
  EXPECT_EQ(echo.Wait(5.0), 0) << "echo did not stop cleanly on SIGTERM";
  EXPECT_EQ(bus.counters().bad, 0);
}

// On udpm, LCM's receive thread keeps at most a subscription's queue
// capacity of messages until someone spins and drops the rest silently
// (memq does not: it checks only at dispatch). A raised capacity keeps a
// burst of chunks whole.
TEST(BusMultiProcess, ARaisedQueueCapacityKeepsABurstThatLcmsDefaultDrops) {
  constexpr int kBurst = 200;
  const SystemConfig system = System();
  auto receive_burst = [&](int capacity) {
    Bus bus(system.EffectiveLcmUrl());
    int got = 0;
    const auto id = bus.Subscribe<bus_probe_t>("TEST_QUEUE_BURST", [&](const bus_probe_t&, const MessageInfo&) { ++got; });
    if (capacity > 0) bus.SetQueueCapacity(id, capacity);
    for (int i = 0; i < kBurst; ++i) bus.Publish("TEST_QUEUE_BURST", Probe(64, static_cast<uint8_t>(i)));
    // No spin while the receive thread takes them in.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    bus.SpinUntil([&] { return got == kBurst; }, 2.0);
    return got;
  };
  // LCM 1.3.1 keeps capacity + 1 (it compares with <=).
  EXPECT_LE(receive_burst(0), Bus::kLcmDefaultQueueCapacity + 1);
  EXPECT_EQ(receive_burst(2 * kBurst), kBurst);
}

TEST(BusMultiProcess, LcmLoggerRecordsWhatLogFileReadsBack) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const SystemConfig system = System();
  const std::string url = system.EffectiveLcmUrl();
  const std::string log_path = testing::TempDir() + "/bus_multiprocess_test.lcmlog";
  std::filesystem::remove(log_path);
  // `lcm-logger -l URL` is broken in 1.3.1: the URL goes in --lcm-url=.
  test::ChildProcess logger({"lcm-logger", "--quiet", "--force", "--lcm-url=" + url, log_path});

  Bus bus(url);
  // Wait until the logger is listening: its log file grows once it records.
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        bus.Publish("WARMUP", heartbeat_t());
        std::error_code error;
        return std::filesystem::file_size(log_path, error) > 0 && !error;
      },
      10.0))
      << "lcm-logger recorded nothing";

  std::vector<std::pair<std::string, std::vector<uint8_t>>> sent;
  for (int i = 0; i < 20; ++i) {
    heartbeat_t m{};
    m.utime = NowUtime();
    m.process = "bus_multiprocess_test";
    m.num_counters = 1;
    m.counter_names = {"i"};
    m.counter_values = {i};
    std::vector<uint8_t> bytes(m.getEncodedSize());
    m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    bus.PublishRaw(system.channels.heartbeat, bytes.data(), bytes.size());
    sent.emplace_back(system.channels.heartbeat, bytes);
  }
  // One message of about 900 KB: needs recv_buf_size in the URL to arrive.
  const bus_probe_t big = Probe(900'000, 3);
  std::vector<uint8_t> big_bytes(big.getEncodedSize());
  big.encode(big_bytes.data(), 0, static_cast<int>(big_bytes.size()));
  bus.PublishRaw(system.channels.bus_probe, big_bytes.data(), big_bytes.size());
  sent.emplace_back(system.channels.bus_probe, big_bytes);
  bus.SpinFor(0.5);  // > the logger's 100 ms flush interval
  logger.Signal(SIGINT);
  ASSERT_EQ(logger.Wait(5.0), 0);

  lcm::LogFile log(log_path, "r");
  ASSERT_TRUE(log.good());
  std::vector<std::pair<std::string, std::vector<uint8_t>>> read;
  while (const lcm::LogEvent* event = log.readNextEvent()) {
    if (event->channel == "WARMUP") continue;
    const auto* data = static_cast<const uint8_t*>(event->data);
    read.emplace_back(event->channel, std::vector<uint8_t>(data, data + event->datalen));
  }
  ASSERT_EQ(read.size(), sent.size());
  for (size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(read[i].first, sent[i].first) << "event " << i;
    EXPECT_EQ(read[i].second, sent[i].second) << "event " << i;
  }
  heartbeat_t decoded{};
  ASSERT_EQ(decoded.decode(read[19].second.data(), 0, static_cast<int>(read[19].second.size())),
            static_cast<int>(read[19].second.size()));
  EXPECT_EQ(decoded.counter_values[0], 19);
}

}  // namespace
}  // namespace frontel
