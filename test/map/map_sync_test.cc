// MAP_SYNC between MapService and SyncClient through an in-process transport
// that can drop messages at random: from empty, incremental, under 10% loss,
// joining mid-stream, and after the server went back to an older snapshot.

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <deque>
#include <random>
#include <variant>

#include "frontel/bus/map_codec.h"
#include "frontel/map/map_service.h"
#include "frontel/map/sync_client.h"
#include "map_test_util.h"

namespace frontel::map {
namespace {

constexpr double kLoss = 0.10;
constexpr double kTickS = 0.01;  // simulated time per transport step

MapParams ServerParams() {
  MapParams p;
  p.snapshot_dir = "";
  p.max_message_bytes = 16 * 1024;  // many chunks even for small maps
  return p;
}

// Every message of both directions goes through here; each may be dropped.
class LossyLink {
 public:
  LossyLink(MapService& server, SyncClient& client, double loss, uint32_t seed)
      : server_(server), client_(client), loss_(loss), random_(seed) {}

  void ToServer(const std::optional<map_sync_request_t>& r) {
    if (r) to_server_.push_back(*r);
  }

  /// Moves one simulated tick: delivers what is in flight (or drops it) and
  /// lets the client time out.
  void Step() {
    now_s_ += kTickS;
    std::deque<map_sync_request_t> requests;
    requests.swap(to_server_);
    for (const auto& r : requests) {
      ++sent_;
      if (Drop()) continue;
      const SyncResponse response = server_.OnSyncRequest(r, 0);
      for (const auto& m : response.replies) to_client_.emplace_back(m);
      for (const auto& m : response.digests) to_client_.emplace_back(m);
    }
    std::deque<std::variant<map_sync_reply_t, map_digest_t>> messages;
    messages.swap(to_client_);
    for (const auto& m : messages) {
      ++sent_;
      if (Drop()) continue;
      if (const auto* reply = std::get_if<map_sync_reply_t>(&m)) {
        client_.OnReply(*reply, now_s_);
      } else {
        ToServer(client_.OnDigest(std::get<map_digest_t>(m), now_s_));
      }
    }
    ToServer(client_.Poll(now_s_));
  }

  /// Runs until the client holds `version` exactly or max_steps pass.
  bool SyncTo(int64_t version, int max_steps = 20000) {
    ToServer(client_.RequestUpdate(now_s_));
    for (int i = 0; i < max_steps; ++i) {
      Step();
      if (!client_.syncing() && client_.synced_version() >= version) return true;
      if (!client_.syncing()) ToServer(client_.RequestUpdate(now_s_));
    }
    return false;
  }

  int64_t sent() const { return sent_; }
  int64_t dropped() const { return dropped_; }
  double now_s() const { return now_s_; }

 private:
  bool Drop() {
    if (std::uniform_real_distribution<double>(0, 1)(random_) >= loss_) return false;
    ++dropped_;
    return true;
  }

  MapService& server_;
  SyncClient& client_;
  double loss_;
  std::mt19937 random_;
  double now_s_ = 0;
  int64_t sent_ = 0, dropped_ = 0;
  std::deque<map_sync_request_t> to_server_;
  std::deque<std::variant<map_sync_reply_t, map_digest_t>> to_client_;
};

// The replica equals the server: same non-empty blocks, versions, checksums,
// and (float32) the same elements.
void ExpectReplicaEquals(const MapStore& server, const SyncClient& client, bool exact_elements) {
  size_t non_empty = 0;
  for (const auto& [key, block] : server.blocks()) {
    if (block.empty()) {
      EXPECT_FALSE(client.blocks().count(key)) << "deleted block still in the replica";
      continue;
    }
    ++non_empty;
    const auto it = client.blocks().find(key);
    ASSERT_NE(it, client.blocks().end()) << "block missing from the replica";
    EXPECT_EQ(it->second.version, block.version);
    EXPECT_EQ(it->second.checksum, block.checksum);
    ASSERT_EQ(it->second.surfels.size(), block.surfels.size());
    ASSERT_EQ(it->second.frontels.size(), block.frontels.size());
    if (exact_elements) {
      EXPECT_EQ(ElementsChecksum(it->second.surfels, it->second.frontels), block.checksum);
    } else {
      for (size_t i = 0; i < block.surfels.size(); ++i) {
        EXPECT_EQ(it->second.surfels[i].position_W, block.surfels[i].position_W);
        const Eigen::Vector3d a = it->second.surfels[i].normal_W.cast<double>().normalized();
        const Eigen::Vector3d b = block.surfels[i].normal_W.cast<double>().normalized();
        EXPECT_LT(std::atan2(a.cross(b).norm(), a.dot(b)), kCompact16MaxNormalErrorRad);
      }
    }
  }
  EXPECT_EQ(client.blocks().size(), non_empty);
  // The one number the heartbeats carry (map_digest) agrees too.
  EXPECT_EQ(client.synced_digest_hash(), DigestHash(server.blocks()));
}

std::string Feed(MapService& server, const MapDelta& delta, double block_size_m) {
  for (const auto& chunk : EncodeDelta(delta, block_size_m, map_block_t::LAYOUT_FLOAT32, 64 * 1024, 1)) {
    std::string error;
    if (server.OnDeltaChunk(chunk, 0, &error) == MapService::DeltaResult::kRejected) return error;
  }
  return "";
}

TEST(MapSync, FromEmptyThenIncremental) {
  std::mt19937 random(11);
  MapService server(ServerParams());
  for (int i = 1; i <= 5; ++i) {
    ASSERT_EQ(Feed(server, test::RandomDelta(random, "tsdf", i, 3000, -1.0f, 1.0f), 0.25), "");
  }
  ASSERT_EQ(server.store().version(), 5);
  SyncClientParams params;
  params.layout = "float32";
  SyncClient client("scorer", params);
  LossyLink link(server, client, 0.0, 1);
  ASSERT_TRUE(link.SyncTo(5));
  EXPECT_EQ(client.synced_version(), 5);
  ExpectReplicaEquals(server.store(), client, true);
  const int64_t full_bytes = client.stats().bytes_received;

  // One local extraction: the next round carries only the blocks it changed.
  MapDelta local = test::RandomDelta(random, "tsdf", 6, 50, 0.0f, 0.2f);
  local.clear_regions.push_back(ClearRegion::Box({0, 0, 0}, {0.2, 0.2, 0.2}));
  ASSERT_EQ(Feed(server, local, 0.25), "");
  ASSERT_TRUE(link.SyncTo(6));
  ExpectReplicaEquals(server.store(), client, true);
  const int64_t incremental_bytes = client.stats().bytes_received - full_bytes;
  EXPECT_GT(incremental_bytes, 0);
  EXPECT_LT(incremental_bytes * 20, full_bytes) << "an incremental sync should not resend the map";

  // A region emptied on the server disappears from the replica.
  MapDelta wipe;
  wipe.source = "tsdf";
  wipe.delta_id = 7;
  wipe.clear_regions.push_back(ClearRegion::Sphere({0.5, 0.5, 0.5}, 0.4));
  ASSERT_EQ(Feed(server, wipe, 0.25), "");
  ASSERT_TRUE(link.SyncTo(7));
  ExpectReplicaEquals(server.store(), client, true);
}

TEST(MapSync, TheDigestHashNamesEveryNonEmptyBlockItsVersionAndChecksum) {
  std::mt19937 random(14);
  MapService server(ServerParams());
  ASSERT_EQ(Feed(server, test::RandomDelta(random, "tsdf", 1, 2000, -1.0f, 1.0f), 0.25), "");
  std::map<BlockKey, Block> blocks = server.store().blocks();
  const uint64_t hash = DigestHash(blocks);
  EXPECT_EQ(DigestHash(blocks), hash) << "not a function of the blocks";
  EXPECT_NE(hash, DigestHash({})) << "an empty map hashes like a full one";
  // An empty block (a tombstone) is not in the digest, so not in the hash.
  std::map<BlockKey, Block> with_tombstone = blocks;
  with_tombstone[{100, 100, 100}] = Block{};
  EXPECT_EQ(DigestHash(with_tombstone), hash);
  // Any block's version, checksum or key changed: another hash.
  std::map<BlockKey, Block> changed = blocks;
  ++changed.begin()->second.version;
  EXPECT_NE(DigestHash(changed), hash);
  changed = blocks;
  changed.rbegin()->second.checksum ^= 1;
  EXPECT_NE(DigestHash(changed), hash);
  changed = blocks;
  auto node = changed.extract(changed.begin());
  node.key()[2] += 1000;
  changed.insert(std::move(node));
  EXPECT_NE(DigestHash(changed), hash);
  // The heartbeat counter keeps the top 52 bits: a double holds it exactly.
  const int64_t counter = DigestCounter(hash);
  EXPECT_GE(counter, 0);
  EXPECT_LT(counter, int64_t{1} << 52);
  EXPECT_EQ(static_cast<int64_t>(static_cast<double>(counter)), counter);
}

TEST(MapSync, ConvergesWithTenPercentLossBothLayouts) {
  for (const std::string layout : {"float32", "compact16"}) {
    SCOPED_TRACE(layout);
    std::mt19937 random(12);
    MapService server(ServerParams());
    SyncClientParams params;
    params.layout = layout;
    params.request_timeout_s = 0.2;
    SyncClient client("scorer", params);
    LossyLink link(server, client, kLoss, 99);
    int64_t id = 1;
    for (int round = 0; round < 4; ++round) {
      for (int i = 0; i < 5; ++i, ++id) {
        MapDelta d = test::RandomDelta(random, "tsdf", id, 4000, -1.5f, 1.5f);
        d.clear_regions.push_back(ClearRegion::Sphere({0.3 * i - 0.6, 0, 0}, 0.3));
        ASSERT_EQ(Feed(server, d, 0.25), "");
      }
      ASSERT_TRUE(link.SyncTo(server.store().version())) << "no convergence in round " << round;
      ExpectReplicaEquals(server.store(), client, layout == "float32");
    }
    EXPECT_GT(link.dropped(), 0);
    EXPECT_GT(client.stats().repairs + client.stats().resends, 0) << "the loss should have needed repairs";
    RecordProperty(layout + "_dropped", std::to_string(link.dropped()) + " of " + std::to_string(link.sent()));
  }
}

TEST(MapSync, ClientJoiningMidStreamConverges) {
  std::mt19937 random(13);
  MapService server(ServerParams());
  SyncClientParams params;
  params.request_timeout_s = 0.2;
  params.layout = "float32";
  SyncClient early("early", params), late("late", params);
  LossyLink early_link(server, early, kLoss, 5), late_link(server, late, kLoss, 6);
  int64_t id = 1;
  for (int i = 0; i < 10; ++i) ASSERT_EQ(Feed(server, test::RandomDelta(random, "tsdf", id++, 2000, -1, 1), 0.25), "");
  ASSERT_TRUE(early_link.SyncTo(server.store().version()));

  // The late client starts while deltas keep arriving between its steps.
  late_link.ToServer(late.RequestUpdate(late_link.now_s()));
  for (int step = 0; step < 30; ++step) {
    late_link.Step();
    if (step % 3 == 0) {
      MapDelta d = test::RandomDelta(random, "tsdf", id++, 500, -1, 1);
      d.clear_regions.push_back(ClearRegion::Box({-0.2, -0.2, -0.2}, {0.2, 0.2, 0.2}));
      ASSERT_EQ(Feed(server, d, 0.25), "");
    }
  }
  ASSERT_TRUE(late_link.SyncTo(server.store().version()));
  ASSERT_TRUE(early_link.SyncTo(server.store().version()));
  ExpectReplicaEquals(server.store(), late, true);
  ExpectReplicaEquals(server.store(), early, true);
}

TEST(MapSync, ReplicaFollowsAServerThatWentBack) {
  // A server restarted from an older snapshot has a lower version: the
  // replica must follow it, not keep what the server no longer has.
  std::mt19937 random(14);
  MapService newer(ServerParams());
  for (int i = 1; i <= 4; ++i) ASSERT_EQ(Feed(newer, test::RandomDelta(random, "tsdf", i, 1000, -1, 1), 0.25), "");
  SyncClientParams params;
  params.layout = "float32";
  SyncClient client("scorer", params);
  LossyLink link(newer, client, 0.0, 1);
  ASSERT_TRUE(link.SyncTo(4));

  std::mt19937 other(15);
  MapService older(ServerParams());
  for (int i = 1; i <= 2; ++i) ASSERT_EQ(Feed(older, test::RandomDelta(other, "tsdf", i, 1000, -1, 1), 0.25), "");
  LossyLink back(older, client, 0.0, 2);
  back.ToServer(client.RequestUpdate(0));
  ASSERT_TRUE(back.SyncTo(2));
  EXPECT_EQ(client.synced_version(), 2);
  ExpectReplicaEquals(older.store(), client, true);
}

// Reply chunks are encoded when their turn comes, not when the request
// arrives: a block changed between the plan and its chunk travels in its new
// version; one changed after its chunk went is repaired by the digest round
// (the digest is read after the last chunk). num_chunks is the plan's, and
// every index of it is sent once.
TEST(MapSync, ChunksEncodedAsTheyGoCarryLaterChangesAndTheDigestRepairsTheRest) {
  std::mt19937 random(21);
  MapService server(ServerParams());
  for (int i = 1; i <= 5; ++i) {
    ASSERT_EQ(Feed(server, test::RandomDelta(random, "tsdf", i, 3000, -1.0f, 1.0f), 0.25), "");
  }
  SyncClientParams params;
  params.layout = "float32";
  SyncClient client("scorer", params);
  const auto request = client.RequestUpdate(0);
  ASSERT_TRUE(request);
  const SyncPlan plan = server.PlanSyncRequest(*request);
  const size_t n = plan.num_chunks();
  ASSERT_GE(n, 4u);
  const BlockKey sent_early = plan.chunks[0].front(), sent_late = plan.chunks[n - 1].back();

  std::vector<int32_t> indices;
  auto deliver = [&](size_t i) {
    const map_sync_reply_t reply = EncodeReplyChunk(server.store(), plan, i, 0);
    EXPECT_EQ(reply.num_chunks, static_cast<int32_t>(n));
    indices.push_back(reply.chunk_index);
    client.OnReply(reply, 0);
  };
  deliver(0);
  deliver(1);
  // A delta now adds an element to a block already sent and to one not sent yet.
  MapDelta later;
  later.source = "tsdf";
  later.delta_id = 6;
  for (const BlockKey& k : {sent_early, sent_late}) {
    later.surfels.push_back(test::MakeElement((k[0] + 0.5f) * 0.25f, (k[1] + 0.5f) * 0.25f, (k[2] + 0.5f) * 0.25f));
  }
  ASSERT_EQ(Feed(server, later, 0.25), "");
  ASSERT_EQ(server.store().Find(sent_late)->version, 6);
  for (size_t i = 2; i < n; ++i) deliver(i);
  std::vector<int32_t> expected(n);
  for (size_t i = 0; i < n; ++i) expected[i] = static_cast<int32_t>(i);
  EXPECT_EQ(indices, expected);
  ASSERT_TRUE(client.blocks().count(sent_late));
  EXPECT_EQ(client.blocks().at(sent_late).version, 6) << "the chunk was encoded before the delta";
  EXPECT_LT(client.blocks().at(sent_early).version, 6);

  // The digest (read now) names only the block changed after its chunk went.
  std::optional<map_sync_request_t> repair;
  for (const map_digest_t& d : MakeDigest(server.store(), request->request_id, "scorer", 16 * 1024, 0)) {
    if (auto r = client.OnDigest(d, 0)) repair = r;
  }
  ASSERT_TRUE(repair);
  ASSERT_EQ(repair->mode, map_sync_request_t::MODE_KEYS);
  ASSERT_EQ(repair->num_keys, 1);
  EXPECT_EQ(BlockKey({repair->keys[0][0], repair->keys[0][1], repair->keys[0][2]}), sent_early);
  const SyncResponse answer = server.OnSyncRequest(*repair, 0);
  for (const auto& r : answer.replies) client.OnReply(r, 0);
  for (const auto& d : answer.digests) EXPECT_FALSE(client.OnDigest(d, 0));
  EXPECT_FALSE(client.syncing());
  EXPECT_EQ(client.synced_version(), 6);
  ExpectReplicaEquals(server.store(), client, true);
}

// The plan packs the chunks as encoding everything at once would.
TEST(MapSync, ThePlanPacksAsEncodingEverythingWould) {
  std::mt19937 random(22);
  MapService server(ServerParams());
  for (int i = 1; i <= 3; ++i) {
    ASSERT_EQ(Feed(server, test::RandomDelta(random, "tsdf", i, 3000, -1.0f, 1.0f), 0.25), "");
  }
  for (const char* layout : {"float32", "compact16"}) {
    SyncClientParams params;
    params.layout = layout;
    SyncClient client("scorer", params);
    const auto request = client.RequestUpdate(0);
    const SyncPlan plan = server.PlanSyncRequest(*request);
    int64_t bytes = 0;
    size_t blocks = 0;
    for (size_t i = 0; i < plan.num_chunks(); ++i) {
      int64_t left_out = 0;
      const map_sync_reply_t reply = EncodeReplyChunk(server.store(), plan, i, 0, &left_out);
      EXPECT_EQ(left_out, 0);
      EXPECT_LE(reply.getEncodedSize(), ServerParams().max_message_bytes);
      EXPECT_EQ(reply.blocks.size(), plan.chunks[i].size());
      bytes += reply.getEncodedSize();
      blocks += reply.blocks.size();
    }
    EXPECT_EQ(static_cast<int64_t>(blocks), server.store().Counts().blocks);
    EXPECT_LE(bytes, plan.planned_bytes) << layout;
  }
}

TEST(MapSync, MalformedRequestsAreRefused) {
  MapService server(ServerParams());
  map_sync_request_t r{};
  r.request_id = 1;
  r.client_id = "x";
  EXPECT_THROW(server.OnSyncRequest(r, 0), std::invalid_argument);  // MODE_INVALID
  r.mode = map_sync_request_t::MODE_KEYS;
  r.num_keys = 5;  // but no keys
  EXPECT_THROW(server.OnSyncRequest(r, 0), std::invalid_argument);
  r.num_keys = 1;
  r.keys = {{1, 2}};  // two indices
  EXPECT_THROW(server.OnSyncRequest(r, 0), std::invalid_argument);
  r.mode = map_sync_request_t::MODE_SINCE;
  r.layout = 42;
  EXPECT_THROW(server.OnSyncRequest(r, 0), std::invalid_argument);
  EXPECT_EQ(server.counters().sync_rejected, 4);
}

}  // namespace
}  // namespace frontel::map
