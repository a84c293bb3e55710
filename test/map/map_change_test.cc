// Change-only deltas (frontel/map_model/change_tracker.h, MapStore's block
// edits, SyncClient applying MAP_DELTA itself): the edits give the map what
// the region deltas gave it, only changed blocks travel, a lost delta is
// repaired, re-sends change nothing, and a replica that applies the deltas
// equals one that syncs.

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "frontel/bus/map_codec.h"
#include "frontel/map/map_service.h"
#include "frontel/map/sync_client.h"
#include "frontel/map_model/change_tracker.h"
#include "map_test_util.h"

namespace frontel::map {
namespace {

constexpr double kBlockM = 0.25;
constexpr double kVoxelM = 0.01;
constexpr size_t kChunkBytes = 16 * 1024;  // many chunks even for small deltas

Element VoxelElement(int x, int y, int z, float tilt) {
  Element e;
  e.position_W = ((Eigen::Vector3d(x, y, z) + Eigen::Vector3d::Constant(0.5)) * kVoxelM).cast<float>();
  e.normal_W = Eigen::Vector3f(tilt, 0.3f * tilt - 0.1f, 1.0f).normalized();
  e.radius_m = static_cast<float>(std::sqrt(3.0) * kVoxelM);
  return e;
}

// What an extraction sends: a box of voxels [lo, hi] cleared and its elements,
// elements on a few surfaces in it, normals varying with `phase`.
MapDelta Extraction(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, int phase, int64_t id) {
  MapDelta d;
  d.source = "tsdf";
  d.delta_id = id;
  d.clear_regions.push_back(
      ClearRegion::Box(lo.cast<double>() * kVoxelM, (hi.cast<double>() + Eigen::Vector3d::Ones()) * kVoxelM));
  for (int z = lo.z(); z <= hi.z(); ++z)
    for (int y = lo.y(); y <= hi.y(); ++y)
      for (int x = lo.x(); x <= hi.x(); ++x) {
        // A surface that grows with the phase, and frontels on another plane.
        if (z == 10 && (x + y) % 3 != 0 && x < 20 + 8 * phase) {
          // Only the voxels near x = 20 + 8 phase change their normal.
          const float tilt = x > 12 + 8 * phase ? 0.05f * static_cast<float>(phase) : 0.0f;
          d.surfels.push_back(VoxelElement(x, y, z, tilt));
        }
        if (y == 7 && x % 2 == 0 && z > phase) d.frontels.push_back(VoxelElement(x, y, z, -0.2f));
      }
  return d;
}

MapDelta Edits(ChangeTracker& tracker, const MapDelta& region) {
  MapDelta out;
  out.source = region.source;
  out.delta_id = region.delta_id;
  out.edits = tracker.Track(region);
  return out;
}

// Through the wire as frontel-tsdf sends and frontel-map decodes it.
MapDelta OverTheWire(const MapDelta& delta, int8_t layout) {
  return DecodeDelta(EncodeDelta(delta, kBlockM, layout, kChunkBytes, 1));
}

std::vector<Element> Sorted(std::vector<Element> v) {
  std::stable_sort(v.begin(), v.end(), ElementLess);
  return v;
}

// Same elements block by block (order aside), empty blocks ignored.
void ExpectSameContents(const std::map<BlockKey, Block>& a, const std::map<BlockKey, Block>& b) {
  std::map<BlockKey, const Block*> na, nb;
  for (const auto& [k, blk] : a)
    if (!blk.empty()) na[k] = &blk;
  for (const auto& [k, blk] : b)
    if (!blk.empty()) nb[k] = &blk;
  ASSERT_EQ(na.size(), nb.size());
  for (const auto& [k, blk] : na) {
    ASSERT_TRUE(nb.count(k)) << "block missing";
    EXPECT_EQ(Sorted(blk->surfels), Sorted(nb[k]->surfels));
    EXPECT_EQ(Sorted(blk->frontels), Sorted(nb[k]->frontels));
  }
}

class ChangeOnly : public ::testing::TestWithParam<int8_t> {};

TEST_P(ChangeOnly, EditsGiveTheMapWhatTheRegionDeltasGave) {
  const int8_t layout = GetParam();
  MapStore by_regions(kBlockM), by_edits(kBlockM);
  ChangeTracker tracker(kBlockM, layout);
  int64_t id = 1;
  for (int phase = 0; phase < 4; ++phase) {
    // The whole volume, then a slab (as a shift extracts), as the tsdf sends them.
    for (const MapDelta& region : {Extraction({0, 0, 0}, {59, 29, 29}, phase, id),
                                   Extraction({30, 0, 0}, {44, 29, 29}, phase + 1, id + 1)}) {
      ASSERT_TRUE(by_regions.Apply(OverTheWire(region, layout)).applied);
      const auto result = by_edits.Apply(OverTheWire(Edits(tracker, region), layout));
      ASSERT_TRUE(result.applied);
      EXPECT_TRUE(result.stale_blocks.empty());
      ++id;
    }
    ++id;
  }
  ExpectSameContents(by_regions.blocks(), by_edits.blocks());
  // The tracker knows what the map holds, checksums included.
  const auto view = tracker.MapView();
  for (const auto& [key, block] : by_edits.blocks()) {
    if (block.empty()) {
      EXPECT_FALSE(view.count(key));
      continue;
    }
    ASSERT_TRUE(view.count(key));
    EXPECT_EQ(view.at(key).checksum, block.checksum);
    EXPECT_EQ(view.at(key).surfels, block.surfels);
  }
  EXPECT_GT(tracker.stats().blocks_diff, 0);
  EXPECT_GT(tracker.stats().blocks_unchanged, 0);
}

INSTANTIATE_TEST_SUITE_P(Layouts, ChangeOnly,
                         ::testing::Values(map_block_t::LAYOUT_FLOAT32, map_block_t::LAYOUT_COMPACT16));

TEST(ChangeOnly, OnlyChangedBlocksTravelAndASmallChangeIsADiff) {
  ChangeTracker tracker(kBlockM, kLayoutCompact16);
  const MapDelta first = Extraction({0, 0, 0}, {59, 29, 29}, 0, 1);
  const std::vector<BlockEdit> all = tracker.Track(first);
  EXPECT_FALSE(all.empty());
  for (const BlockEdit& e : all) EXPECT_EQ(e.kind, BlockEdit::Kind::kFull);  // new blocks go whole
  // The same extraction again: nothing changed, nothing travels.
  MapDelta again = first;
  again.delta_id = 2;
  EXPECT_TRUE(tracker.Track(again).empty());
  // One surfel's normal turns: one block, as a diff of one element.
  MapDelta turned = first;
  turned.delta_id = 3;
  turned.surfels[5].normal_W = Eigen::Vector3f(0.5f, 0.0f, 1.0f).normalized();
  const std::vector<BlockEdit> one = tracker.Track(turned);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].kind, BlockEdit::Kind::kDiff);
  EXPECT_EQ(one[0].surfels.size(), 1u);
  EXPECT_TRUE(one[0].removed_surfels.empty() && one[0].frontels.empty() && one[0].removed_frontels.empty());
  // Another normal with the same compact16 code is no change in compact16.
  MapDelta wobble = turned;
  wobble.delta_id = 4;
  const Eigen::Vector3f n = turned.surfels[5].normal_W;
  int16_t u0, v0, u, v;
  EncodeOctahedral(n, &u0, &v0);
  bool found = false;
  for (int step = 1; step < 100 && !found; ++step) {
    wobble.surfels[5].normal_W = (n + Eigen::Vector3f(1e-6f * static_cast<float>(step), 0, 0)).normalized();
    EncodeOctahedral(wobble.surfels[5].normal_W, &u, &v);
    found = wobble.surfels[5].normal_W != n && u == u0 && v == v0;
  }
  ASSERT_TRUE(found);
  EXPECT_TRUE(tracker.Track(wobble).empty());
}

struct Server {
  MapService service = MapService([] {
    MapParams p;
    p.snapshot_dir = "";
    p.block_size_m = kBlockM;
    return p;
  }());
  std::vector<map_delta_t> Feed(const MapDelta& delta) {
    auto chunks = EncodeDelta(delta, kBlockM, map_block_t::LAYOUT_COMPACT16, kChunkBytes, 1);
    for (const auto& c : chunks) {
      std::string error;
      EXPECT_NE(service.OnDeltaChunk(c, 0, &error), MapService::DeltaResult::kRejected) << error;
    }
    return chunks;
  }
};

std::vector<BlockKey> StaleKeys(const map_status_t& status, int64_t delta_id) {
  std::vector<BlockKey> keys;
  for (size_t i = 0; i < status.stale_keys.size(); ++i) {
    if (status.stale_delta_ids[i] == delta_id)
      keys.push_back({status.stale_keys[i][0], status.stale_keys[i][1], status.stale_keys[i][2]});
  }
  return keys;
}

TEST(ChangeOnly, ALostDeltaIsRepairedAndItsLateResendChangesNothing) {
  Server server;
  ChangeTracker tracker(kBlockM, kLayoutCompact16);
  server.Feed(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 0, 10)));
  const MapDelta lost = Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 1, 11));  // never arrives
  const MapDelta after = Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 2, 12));
  server.Feed(after);
  // Blocks that `lost` changed too cannot take `after`'s diffs: stale, unchanged.
  const map_status_t status = server.service.MakeStatus("map", 0);
  const std::vector<BlockKey> stale = StaleKeys(status, 12);
  ASSERT_FALSE(stale.empty());
  EXPECT_EQ(server.service.counters().edits_stale, static_cast<int64_t>(stale.size()));
  // The producer sends them whole (frontel-tsdf does so on this MAP_STATUS).
  MapDelta repair;
  repair.source = "tsdf";
  repair.delta_id = 13;
  repair.edits = tracker.FullEdits(stale);
  server.Feed(repair);
  auto expect_tracker_view = [&] {
    const auto view = tracker.MapView();
    size_t non_empty = 0;
    for (const auto& [key, block] : server.service.store().blocks()) {
      if (block.empty()) continue;
      ++non_empty;
      ASSERT_TRUE(view.count(key));
      EXPECT_EQ(block.checksum, view.at(key).checksum);
    }
    EXPECT_EQ(non_empty, view.size());
  };
  expect_tracker_view();
  // The lost delta's re-send arrives late: older than the repair, every edit stale.
  const int64_t version = server.service.store().version();
  const uint64_t digest = DigestHash(server.service.store().blocks());
  server.Feed(lost);
  EXPECT_EQ(server.service.store().version(), version + 1);  // applied as a delta, changing no block
  EXPECT_EQ(DigestHash(server.service.store().blocks()), digest);
  EXPECT_EQ(StaleKeys(server.service.MakeStatus("map", 0), 11).size(), lost.edits.size());
  expect_tracker_view();
}

TEST(ChangeOnly, ResendsAndRepeatedEditsAreIdempotent) {
  Server server;
  ChangeTracker tracker(kBlockM, kLayoutCompact16);
  server.Feed(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 0, 1)));
  const MapDelta second = Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 1, 2));
  server.Feed(second);
  const int64_t version = server.service.store().version();
  const uint64_t digest = DigestHash(server.service.store().blocks());
  // The same delta id again (a re-send): a duplicate, nothing changes.
  for (const auto& chunk : EncodeDelta(second, kBlockM, map_block_t::LAYOUT_COMPACT16, kChunkBytes, 2)) {
    EXPECT_EQ(server.service.OnDeltaChunk(chunk, 0), MapService::DeltaResult::kDuplicate);
  }
  EXPECT_EQ(server.service.store().version(), version);
  EXPECT_EQ(DigestHash(server.service.store().blocks()), digest);
  // The same edits under a newer id (the map forgot the id): diffs no longer
  // match their base, whole blocks are what the blocks hold: no block changes.
  std::map<BlockKey, Block> blocks = server.service.store().blocks();
  MapDelta copy = second;
  copy.delta_id = 3;
  const DeltaEffect effect = ApplyDelta(blocks, kBlockM, OverTheWire(copy, kLayoutCompact16), version + 1, true);
  EXPECT_TRUE(effect.changed.empty());
  EXPECT_EQ(DigestHash(blocks), digest);
}

// Deltas to the server and to the replicas; statuses to the replicas.
struct Bus2 {
  Server server;
  SyncClient told{"told", [] {
                    SyncClientParams p;
                    p.layout = "float32";
                    return p;
                  }()};
  SyncClient pulls{"pulls", [] {
                     SyncClientParams p;
                     p.layout = "float32";
                     p.apply_deltas = false;
                     return p;
                   }()};
  int64_t sync_requests = 0;

  // Serves a client's requests until its round ends (no loss here).
  void Serve(SyncClient& client, std::optional<map_sync_request_t> request) {
    double now = 0;
    while (request) {
      if (&client == &told) ++sync_requests;
      const SyncResponse response = server.service.OnSyncRequest(*request, 0);
      for (const auto& r : response.replies) client.OnReply(r, now);
      request.reset();
      for (const auto& d : response.digests) {
        auto next = client.OnDigest(d, now);
        if (next) request = next;
      }
    }
  }
  void Publish(const MapDelta& delta, bool told_hears = true) {
    for (const auto& chunk : server.Feed(delta)) {
      if (told_hears) told.OnDeltaChunk(chunk, 0);
    }
    const map_status_t status = server.service.MakeStatus("map", 0);
    Serve(told, told.OnStatus(status, 0));
    Serve(pulls, pulls.OnStatus(status, 0));
  }
};

void ExpectEqualReplicas(const SyncClient& a, const SyncClient& b, const MapStore& server) {
  ASSERT_EQ(a.blocks().size(), b.blocks().size());
  for (const auto& [key, block] : a.blocks()) {
    ASSERT_TRUE(b.blocks().count(key));
    const Block& other = b.blocks().at(key);
    EXPECT_EQ(block.version, other.version);
    EXPECT_EQ(block.checksum, other.checksum);
    EXPECT_EQ(block.surfels, other.surfels);
    EXPECT_EQ(block.frontels, other.frontels);
  }
  EXPECT_EQ(a.synced_version(), server.version());
  EXPECT_EQ(b.synced_version(), server.version());
  EXPECT_EQ(a.synced_digest_hash(), DigestHash(server.blocks()));
  EXPECT_EQ(b.synced_digest_hash(), DigestHash(server.blocks()));
}

TEST(ChangeOnly, AReplicaApplyingDeltasEqualsOneThatSyncs) {
  Bus2 bus;
  ChangeTracker tracker(kBlockM, kLayoutCompact16);
  bus.Publish(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 0, 100)));
  const int64_t first_sync = bus.sync_requests;  // the first state comes by sync
  EXPECT_GE(first_sync, 1);
  int64_t id = 101;
  for (int phase = 1; phase < 5; ++phase) {
    bus.Publish(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, phase, id++)));
    bus.Publish(Edits(tracker, Extraction({10, 0, 0}, {30, 29, 29}, phase + 2, id++)));
    ExpectEqualReplicas(bus.told, bus.pulls, bus.server.service.store());
  }
  // Region deltas (other producers) are applied the same way.
  std::mt19937 random(7);
  MapDelta region = test::RandomDelta(random, "other", 1, 200, 0.0f, 0.5f);
  region.clear_regions.push_back(ClearRegion::Sphere({0.2, 0.1, 0.1}, 0.08));
  bus.Publish(region);
  ExpectEqualReplicas(bus.told, bus.pulls, bus.server.service.store());
  EXPECT_EQ(bus.sync_requests, first_sync) << "the told replica synced although it heard every delta";
  EXPECT_EQ(bus.told.stats().deltas_applied, 9);
  EXPECT_EQ(bus.told.stats().delta_gaps + bus.told.stats().digest_mismatches, 0);
}

TEST(ChangeOnly, AReplicaThatMissedADeltaSyncsAndThenGoesOnApplying) {
  Bus2 bus;
  ChangeTracker tracker(kBlockM, kLayoutCompact16);
  bus.Publish(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 0, 200)));
  const int64_t first_sync = bus.sync_requests;
  bus.Publish(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 1, 201)), /*told_hears=*/false);
  EXPECT_EQ(bus.told.stats().delta_gaps, 1);
  EXPECT_GT(bus.sync_requests, first_sync);
  ExpectEqualReplicas(bus.told, bus.pulls, bus.server.service.store());
  const int64_t after_gap = bus.sync_requests;
  bus.Publish(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 2, 202)));
  EXPECT_EQ(bus.sync_requests, after_gap);
  ExpectEqualReplicas(bus.told, bus.pulls, bus.server.service.store());
}

TEST(ChangeOnly, AReplicaWhoseBlockDiffersIsRepairedByTheDigest) {
  Bus2 bus;
  ChangeTracker tracker(kBlockM, kLayoutCompact16);
  bus.Publish(Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 0, 300)));
  // A delta the server applies with a stale edit but the replica... is given
  // a different one: the replica's digest then differs and a digest round repairs it.
  const MapDelta next = Edits(tracker, Extraction({0, 0, 0}, {59, 29, 29}, 1, 301));
  MapDelta corrupt = next;
  ASSERT_FALSE(corrupt.edits.empty());
  corrupt.edits.front().checksum ^= 1;  // the replica takes edit checksums as they come
  for (const auto& chunk : bus.server.Feed(next)) (void)chunk;
  for (const auto& chunk : EncodeDelta(corrupt, kBlockM, map_block_t::LAYOUT_COMPACT16, kChunkBytes, 1))
    bus.told.OnDeltaChunk(chunk, 0);
  const map_status_t status = bus.server.service.MakeStatus("map", 0);
  bus.Serve(bus.told, bus.told.OnStatus(status, 0));
  bus.Serve(bus.pulls, bus.pulls.OnStatus(status, 0));
  EXPECT_EQ(bus.told.stats().digest_mismatches, 1);
  ExpectEqualReplicas(bus.told, bus.pulls, bus.server.service.store());
}

TEST(ChangeOnly, BadEditsAreRefusedNamingTheProblem) {
  MapStore store(kBlockM);
  MapDelta d;
  d.source = "x";
  d.delta_id = 1;
  BlockEdit edit;
  edit.key = {0, 0, 0};
  edit.surfels = {VoxelElement(30, 0, 0, 0)};  // x = 0.305 m: block 1
  d.edits.push_back(edit);
  try {
    store.Apply(d);
    FAIL() << "an element outside its block was applied";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("outside the block"), std::string::npos) << e.what();
  }
  d.edits[0].surfels = {VoxelElement(2, 0, 0, 0), VoxelElement(1, 0, 0, 0)};
  EXPECT_THROW(store.Apply(d), std::invalid_argument);  // out of order
  d.edits[0].surfels = {VoxelElement(1, 0, 0, 0)};
  d.edits.push_back(d.edits[0]);
  EXPECT_THROW(store.Apply(d), std::invalid_argument);  // the block twice
  EXPECT_EQ(store.version(), 0);
  // On the wire: removed counts that disagree with the positions.
  map_block_edit_t m = EncodeEdit(d.edits[0], map_block_t::LAYOUT_FLOAT32);
  m.num_removed_surfels = 5;
  EXPECT_THROW(DecodeEdit(m), std::invalid_argument);
  m = EncodeEdit(d.edits[0], map_block_t::LAYOUT_FLOAT32);
  m.kind = 9;
  EXPECT_THROW(DecodeEdit(m), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::map

namespace frontel::map {
namespace {

// The producer's element map (element_map.h): a region delta applies as the
// map applies it, and the journal keeps what changed blocks held before
// (only those), which a tracker built on the map turns into edits.
TEST(ElementMap, AppliesRegionDeltasAndJournalsOnlyTheBlocksThatChange) {
  ElementMap elements(kBlockM);
  elements.set_journal(true);
  elements.Apply(Extraction({0, 0, 0}, {40, 30, 30}, 0, 1));
  MapStore store(kBlockM);
  store.Apply(Extraction({0, 0, 0}, {40, 30, 30}, 0, 1));
  ASSERT_EQ(static_cast<int64_t>(elements.surfel_count()), store.Counts().surfels);
  ASSERT_EQ(static_cast<int64_t>(elements.frontel_count()), store.Counts().frontels);
  ElementJournal journal = elements.TakeJournal();
  EXPECT_EQ(journal.before.size(), elements.blocks().size());  // every block new
  for (const auto& [key, before] : journal.before) EXPECT_TRUE(before.empty());
  // The same extraction again: looked at, nothing journalled.
  elements.Apply(Extraction({0, 0, 0}, {40, 30, 30}, 0, 2));
  journal = elements.TakeJournal();
  EXPECT_TRUE(journal.before.empty());
  EXPECT_EQ(journal.blocks_looked_at, static_cast<int64_t>(elements.blocks().size()));
  // A changed extraction: only the blocks whose elements change, with what they held.
  const std::map<BlockKey, BlockElements> was = elements.blocks();
  elements.Apply(Extraction({0, 0, 0}, {40, 30, 30}, 1, 3));
  journal = elements.TakeJournal();
  ASSERT_FALSE(journal.before.empty());
  for (const auto& [key, before] : journal.before) {
    const auto old = was.find(key);
    const BlockElements held = old == was.end() ? BlockElements{} : old->second;
    EXPECT_EQ(before.surfels, held.surfels);
    EXPECT_EQ(before.frontels, held.frontels);
    const auto now = elements.blocks().find(key);
    EXPECT_TRUE(now == elements.blocks().end() || now->second.surfels != held.surfels ||
                now->second.frontels != held.frontels);
  }
  for (const auto& [key, block] : elements.blocks()) {
    EXPECT_TRUE(std::is_sorted(block.surfels.begin(), block.surfels.end(), ElementLess));
    if (!journal.before.count(key)) {
      EXPECT_EQ(block.surfels, was.at(key).surfels);
    }
  }
  // SetBlock refuses elements outside the block or out of order.
  BlockElements outside;
  outside.surfels.push_back(VoxelElement(30, 0, 0, 0));
  EXPECT_THROW(elements.SetBlock({0, 0, 0}, outside), std::invalid_argument);
  BlockElements unordered;
  unordered.surfels = {VoxelElement(2, 0, 0, 0), VoxelElement(1, 0, 0, 0)};
  EXPECT_THROW(elements.SetBlock({0, 0, 0}, unordered), std::invalid_argument);
  EXPECT_THROW(ElementMap(0.0), std::invalid_argument);
}

TEST(ElementMap, ApplyGroupedGivesWhatApplyGives) {
  // Two maps through the same deltas: one by Apply, the other by
  // ApplyGrouped of the same elements bucketed by block and put in position
  // order here; a new region, a changed re-extraction over part of it, one
  // that clears a block and adds nothing to it.
  ElementMap plain(kBlockM), grouped(kBlockM);
  plain.set_journal(true);
  grouped.set_journal(true);
  const std::vector<MapDelta> deltas = {Extraction({0, 0, 0}, {40, 30, 30}, 0, 1),
                                        Extraction({10, -5, 3}, {52, 22, 31}, 1, 2),
                                        Extraction({-3, 0, 0}, {30, 30, 12}, 2, 3)};
  for (MapDelta delta : deltas) {
    if (delta.delta_id == 3) delta.surfels.clear();  // a region cleared of its surfels
    plain.Apply(delta);
    std::map<BlockKey, BlockElements> by_block;
    for (const Element& e : delta.surfels) by_block[BlockKeyOf(e.position_W, kBlockM)].surfels.push_back(e);
    for (const Element& e : delta.frontels) by_block[BlockKeyOf(e.position_W, kBlockM)].frontels.push_back(e);
    std::vector<std::pair<BlockKey, BlockElements>> added;
    for (auto& [key, block] : by_block) {
      std::sort(block.surfels.begin(), block.surfels.end(), ElementLess);
      std::sort(block.frontels.begin(), block.frontels.end(), ElementLess);
      added.emplace_back(key, std::move(block));
    }
    std::reverse(added.begin(), added.end());  // blocks in any order
    grouped.ApplyGrouped(delta.clear_regions, std::move(added));
    ASSERT_EQ(plain.blocks().size(), grouped.blocks().size()) << "delta " << delta.delta_id;
    for (const auto& [key, block] : plain.blocks()) {
      ASSERT_TRUE(grouped.blocks().count(key));
      EXPECT_EQ(block.surfels, grouped.blocks().at(key).surfels);
      EXPECT_EQ(block.frontels, grouped.blocks().at(key).frontels);
    }
    const ElementJournal a = plain.TakeJournal(), b = grouped.TakeJournal();
    EXPECT_EQ(a.blocks_looked_at, b.blocks_looked_at);
    ASSERT_EQ(a.before.size(), b.before.size());
    for (const auto& [key, before] : a.before) {
      ASSERT_TRUE(b.before.count(key));
      EXPECT_EQ(before.surfels, b.before.at(key).surfels);
      EXPECT_EQ(before.frontels, b.before.at(key).frontels);
    }
  }
  EXPECT_EQ(plain.surfel_count(), grouped.surfel_count());
  EXPECT_GT(plain.surfel_count(), 30u);
  EXPECT_GT(plain.blocks().size(), 4u);
  // A block named twice, or out of position order, is refused by name.
  BlockElements one;
  one.surfels.push_back(VoxelElement(1, 1, 1, 0));
  try {
    grouped.ApplyGrouped({}, {{BlockKey{0, 0, 0}, one}, {BlockKey{0, 0, 0}, one}});
    ADD_FAILURE() << "a block named twice was taken";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("named twice"), std::string::npos) << error.what();
  }
  BlockElements unordered;
  unordered.frontels = {VoxelElement(2, 0, 0, 0), VoxelElement(1, 0, 0, 0)};
  try {
    grouped.ApplyGrouped({}, {{BlockKey{0, 0, 0}, unordered}});
    ADD_FAILURE() << "elements out of order were taken";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("out of position order"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace frontel::map
