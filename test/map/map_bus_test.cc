// frontel-map as a process on udpm:// inside the private namespace, with an
// nftables rule dropping 10% of the UDP packets at random: deltas re-sent
// until MAP_STATUS names them, two replicas (one from the start, one joining
// mid-stream) that converge with checksums equal to a local reference, and a
// restarted server that reloads its snapshot.

#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "frontel/bus/bus.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/map/delta_log.h"
#include "frontel/map/map_node.h"
#include "frontel/map_model/map_store.h"
#include "frontel/map_status_t.hpp"
#include "map_test_util.h"
#include "support/test_support.h"

namespace frontel::map {
namespace {

namespace fs = std::filesystem;

constexpr double kDeltaRetryS = 0.5;
constexpr double kDeltaTimeoutS = 30.0;
constexpr double kSyncTimeoutS = 60.0;

SystemConfig System() { return SystemConfig::LoadFile(frontel::test::SourceDir() + "/config/system.yaml"); }

std::vector<std::string> ServerCommand(const std::string& snapshot_dir) {
  return {frontel::test::BinaryDir() + "/bin/frontel-map", "--config",
          frontel::test::SourceDir() + "/config/system.yaml", "--snapshot-dir", snapshot_dir};
}

// The producer's side of the contract: re-send a delta until MAP_STATUS says
// which version holds it.
class DeltaSender {
 public:
  DeltaSender(Bus& bus, const ChannelNames& channels) : bus_(bus), channels_(channels) {
    bus_.Subscribe<map_status_t>(channels_.map_status, [this](const map_status_t& s, const MessageInfo&) {
      last_status_ = s;
      for (int i = 0; i < s.num_applied; ++i) applied_[s.applied_delta_ids[i]] = s.applied_versions[i];
    });
  }

  std::optional<int64_t> Send(const MapDelta& delta) {
    const auto chunks = EncodeDelta(delta, 0.25, map_block_t::LAYOUT_FLOAT32, 64 * 1024, NowUtime());
    const double end = MonotonicSeconds() + kDeltaTimeoutS;
    while (MonotonicSeconds() < end) {
      for (const auto& c : chunks) bus_.Publish(channels_.map_delta, c);
      ++sends_;
      if (bus_.SpinUntil([&] { return applied_.count(delta.delta_id) > 0; }, kDeltaRetryS)) {
        return applied_[delta.delta_id];
      }
    }
    return std::nullopt;
  }

  const std::optional<map_status_t>& last_status() const { return last_status_; }
  int64_t sends() const { return sends_; }

 private:
  Bus& bus_;
  ChannelNames channels_;
  std::map<int64_t, int64_t> applied_;
  std::optional<map_status_t> last_status_;
  int64_t sends_ = 0;
};

// Packets the nftables rule has dropped (its counter), -1 if unreadable.
int64_t DroppedPackets() {
  FILE* nft = ::popen("nft list chain ip frontel_loss in", "r");
  if (!nft) return -1;
  std::string text;
  char buffer[512];
  while (std::fgets(buffer, sizeof(buffer), nft)) text += buffer;
  ::pclose(nft);
  const size_t at = text.find("counter packets ");
  return at == std::string::npos ? -1 : std::stoll(text.substr(at + 16));
}

void ExpectReplicaMatches(const MapStore& reference, SyncClient& client) {
  size_t non_empty = 0;
  for (const auto& [key, block] : reference.blocks()) {
    if (block.empty()) continue;
    ++non_empty;
    const auto it = client.blocks().find(key);
    ASSERT_NE(it, client.blocks().end());
    EXPECT_EQ(it->second.version, block.version);
    EXPECT_EQ(it->second.checksum, block.checksum);
    EXPECT_EQ(it->second.size(), block.size());
  }
  EXPECT_EQ(client.blocks().size(), non_empty);
}

TEST(MapBus, ConvergesWithTenPercentPacketLossAndSurvivesARestart) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const SystemConfig system = System();
  ASSERT_EQ(system.EffectiveLcmUrl().rfind("udpm://", 0), 0u) << "this test is about the UDP bus";
  // Drop 10% of the UDP packets to the LCM port, at random (this namespace only).
  ASSERT_EQ(std::system("nft add table ip frontel_loss && "
                        "nft add chain ip frontel_loss in '{ type filter hook input priority 0; }' && "
                        "nft add rule ip frontel_loss in udp dport 7667 numgen random mod 10 0 counter drop"),
            0)
      << "cannot install the nftables loss rule";

  const fs::path snapshot_dir = fs::temp_directory_path() / ("frontel-map-bus-" + std::to_string(::getpid()));
  fs::remove_all(snapshot_dir);
  Bus bus(system.EffectiveLcmUrl());
  DeltaSender sender(bus, system.channels);
  SyncClientParams float32;
  float32.layout = "float32";
  float32.request_timeout_s = 0.5;
  SyncClientParams compact = float32;
  compact.layout = "server";
  SyncClientNode early(bus, system.channels, float32, "early");

  auto server = std::make_unique<frontel::test::ChildProcess>(ServerCommand(snapshot_dir.string()));
  ASSERT_TRUE(bus.SpinUntil([&] { return sender.last_status().has_value(); }, 15.0)) << "no MAP_STATUS";

  std::mt19937 random(31);
  MapStore reference(0.25);
  std::unique_ptr<SyncClientNode> late;
  const int kDeltas = 12;
  for (int64_t id = 1; id <= kDeltas; ++id) {
    MapDelta d = test::RandomDelta(random, "bus-test", id, 4000, -1.0f, 1.0f);
    d.clear_regions.push_back(ClearRegion::Box({-0.3 + 0.05 * id, -0.5, -0.5}, {0.1 + 0.05 * id, 0.5, 0.5}));
    const auto version = sender.Send(d);
    ASSERT_TRUE(version) << "delta " << id << " never applied";
    EXPECT_EQ(*version, reference.Apply(d).version);
    if (id == kDeltas / 2) late = std::make_unique<SyncClientNode>(bus, system.channels, compact, "late");
  }
  const int64_t dropped_packets = DroppedPackets();
  EXPECT_GT(dropped_packets, 0) << "the nftables rule dropped nothing";

  ASSERT_TRUE(early.SyncUntil(kDeltas, kSyncTimeoutS)) << "early replica at " << early.client().synced_version();
  ASSERT_TRUE(late->SyncUntil(kDeltas, kSyncTimeoutS)) << "late replica at " << late->client().synced_version();
  ExpectReplicaMatches(reference, early.client());
  ExpectReplicaMatches(reference, late->client());
  for (auto* client : {&early.client(), &late->client()}) {
    const auto& s = client->stats();
    std::printf("replica %s: version %lld, %lld requests (%lld resends, %lld repair rounds), %lld blocks received\n",
                client->client_id().c_str(), static_cast<long long>(client->synced_version()),
                static_cast<long long>(s.requests_sent), static_cast<long long>(s.resends),
                static_cast<long long>(s.repairs), static_cast<long long>(s.blocks_received));
  }
  std::printf("%d deltas needed %lld sends; nftables dropped %lld packets so far\n", kDeltas,
              static_cast<long long>(sender.sends()), static_cast<long long>(dropped_packets));
  for (const auto& [key, block] : early.client().blocks()) {
    EXPECT_EQ(ElementsChecksum(block.surfels, block.frontels), block.checksum);  // float32: exact content
  }

  // Killed (no clean stop, so no last full snapshot) and restarted: every
  // delta MAP_STATUS listed was on disk, in a snapshot or the delta log
  // after it; the new process loads the one and replays the other.
  size_t logged = 0;
  for (const auto& [version, path] : ListDeltaLogs(snapshot_dir.string())) logged += ReadDeltaLog(path).deltas.size();
  EXPECT_GT(logged, 0u) << "the deltas after the first all went into full snapshots";
  server->Signal(SIGKILL);
  server->Wait(15);
  server = std::make_unique<frontel::test::ChildProcess>(ServerCommand(snapshot_dir.string()));
  SyncClientNode fresh(bus, system.channels, float32, "fresh");
  ASSERT_TRUE(fresh.SyncUntil(kDeltas, kSyncTimeoutS)) << "replica of the restarted server at "
                                                       << fresh.client().synced_version();
  ExpectReplicaMatches(reference, fresh.client());
  // A delta re-sent after the restart is recognised as applied.
  std::mt19937 again(31);
  const MapDelta first = test::RandomDelta(again, "bus-test", 1, 4000, -1.0f, 1.0f);
  for (int i = 0; i < 3; ++i) {
    for (const auto& c : EncodeDelta(first, 0.25, map_block_t::LAYOUT_FLOAT32, 64 * 1024, NowUtime())) {
      bus.Publish(system.channels.map_delta, c);
    }
    bus.SpinFor(0.3);
  }
  bus.SpinFor(1.5);  // at least one more 1 Hz status
  ASSERT_TRUE(sender.last_status());
  EXPECT_EQ(sender.last_status()->map_version, kDeltas);

  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(15), 0);
  fs::remove_all(snapshot_dir);
}

}  // namespace
}  // namespace frontel::map
