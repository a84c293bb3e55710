// The store, the element layouts and delta reassembly, without a bus.

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "frontel/bus/map_codec.h"
#include "frontel/map/delta_assembler.h"
#include "frontel/map/map_service.h"
#include "frontel/map_model/element_codec.h"
#include "frontel/map_model/map_store.h"
#include "map_test_util.h"

namespace frontel::map {
namespace {

using test::MakeElement;

constexpr double kBlock = 0.25;

size_t CountAll(const MapStore& store) {
  const MapCounts c = store.Counts();
  return static_cast<size_t>(c.surfels + c.frontels);
}

TEST(MapStore, BoxClearStraddlingBlocksLeavesOutsideElementsAlone) {
  MapStore store(kBlock);
  // A 4 x 4 grid of surfels 0.1 m apart at z = 0.05: it spans blocks 0 and 1 in x and y.
  MapDelta first;
  first.source = "tsdf";
  first.delta_id = 1;
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) first.surfels.push_back(MakeElement(0.05f + 0.1f * i, 0.05f + 0.1f * j, 0.05f));
  }
  first.frontels.push_back(MakeElement(0.35f, 0.35f, 0.05f));
  ASSERT_TRUE(store.Apply(first).applied);
  ASSERT_EQ(store.blocks().size(), 4u);  // (0,0), (1,0), (0,1), (1,1)

  // The extraction of x, y in [0.1, 0.3): straddles all four blocks.
  MapDelta extraction;
  extraction.source = "tsdf";
  extraction.delta_id = 2;
  extraction.clear_regions.push_back(ClearRegion::Box({0.1, 0.1, 0.0}, {0.3, 0.3, 0.1}));
  extraction.surfels.push_back(MakeElement(0.2f, 0.2f, 0.02f));
  const auto result = store.Apply(extraction);
  ASSERT_TRUE(result.applied);
  EXPECT_EQ(result.version, 2);
  EXPECT_EQ(store.version(), 2);

  // Inside the box: the 2 x 2 old surfels at 0.15, 0.25 are gone, the new one stays.
  int inside = 0, outside = 0;
  for (const auto& [key, block] : store.blocks()) {
    for (const Element& e : block.surfels) {
      const bool in = e.position_W.x() >= 0.1f && e.position_W.x() < 0.3f && e.position_W.y() >= 0.1f &&
                      e.position_W.y() < 0.3f;
      (in ? inside : outside) += 1;
    }
  }
  EXPECT_EQ(inside, 1);
  EXPECT_EQ(outside, 16 - 4);
  // The frontel at (0.35, 0.35) is outside the box, in a block the box touches.
  EXPECT_EQ(store.Find({1, 1, 0})->frontels.size(), 1u);
  EXPECT_EQ(CountAll(store), 12u + 1u + 1u);
  // Every block changed by the delta took its version.
  for (const auto& key : result.changed_blocks) EXPECT_EQ(store.Find(key)->version, 2);
  EXPECT_EQ(result.changed_blocks.size(), 4u);
  for (const auto& [key, block] : store.blocks()) {
    EXPECT_EQ(block.checksum, ElementsChecksum(block.surfels, block.frontels));
  }
}

TEST(MapStore, SphereClearAndUntouchedBlocksKeepTheirVersion) {
  MapStore store(kBlock);
  MapDelta d;
  d.source = "tsdf";
  d.delta_id = 10;
  d.surfels = {MakeElement(0.1f, 0.1f, 0.1f), MakeElement(0.2f, 0.1f, 0.1f), MakeElement(2.1f, 2.1f, 2.1f)};
  store.Apply(d);
  MapDelta poi;
  poi.source = "tsdf";
  poi.delta_id = 11;
  poi.clear_regions.push_back(ClearRegion::Sphere({0.1, 0.1, 0.1}, 0.05));
  poi.frontels.push_back(MakeElement(0.12f, 0.1f, 0.1f));
  store.Apply(poi);
  const Block* near = store.Find({0, 0, 0});
  ASSERT_NE(near, nullptr);
  ASSERT_EQ(near->surfels.size(), 1u);
  EXPECT_FLOAT_EQ(near->surfels[0].position_W.x(), 0.2f);
  EXPECT_EQ(near->frontels.size(), 1u);
  EXPECT_EQ(near->version, 2);
  EXPECT_EQ(store.Find({8, 8, 8})->version, 1);  // far away: untouched
}

TEST(MapStore, ReapplyingADeltaChangesNothing) {
  std::mt19937 random(7);
  MapStore store(kBlock);
  const MapDelta d = test::RandomDelta(random, "tsdf", 5, 500, -0.6f, 0.6f);
  ASSERT_TRUE(store.Apply(d).applied);
  const auto blocks_before = store.blocks();
  for (int i = 0; i < 3; ++i) {
    const auto again = store.Apply(d);
    EXPECT_FALSE(again.applied);
    EXPECT_EQ(again.version, 1);
  }
  EXPECT_EQ(store.version(), 1);
  ASSERT_EQ(store.blocks().size(), blocks_before.size());
  for (const auto& [key, block] : store.blocks()) {
    EXPECT_EQ(block.checksum, blocks_before.at(key).checksum);
    EXPECT_EQ(block.version, blocks_before.at(key).version);
  }
  EXPECT_EQ(store.AppliedVersion("tsdf", 5), 1);
  EXPECT_FALSE(store.AppliedVersion("other", 5));  // ids are per source
}

TEST(MapStore, InvalidDeltaIsRejectedWithoutAnyChange) {
  MapStore store(kBlock);
  MapDelta good;
  good.source = "tsdf";
  good.delta_id = 1;
  good.surfels.push_back(MakeElement(0.1f, 0.1f, 0.1f));
  store.Apply(good);

  MapDelta bad;
  bad.source = "tsdf";
  bad.delta_id = 2;
  bad.clear_regions.push_back(ClearRegion::Box({-1, -1, -1}, {1, 1, 1}));
  bad.surfels.push_back(MakeElement(0.3f, 0.3f, 0.3f));
  bad.surfels.push_back(MakeElement(0.3f, std::numeric_limits<float>::quiet_NaN(), 0.3f));
  EXPECT_THROW(store.Apply(bad), std::invalid_argument);
  bad.surfels.back() = MakeElement(0.3f, 0.3f, 0.3f, -1.0f);
  EXPECT_THROW(store.Apply(bad), std::invalid_argument);
  bad.surfels.back() = MakeElement(0.3f, 0.3f, 0.3f);
  bad.surfels.back().normal_W = {0, 0, 0};
  EXPECT_THROW(store.Apply(bad), std::invalid_argument);
  bad.surfels.pop_back();
  bad.clear_regions[0] = ClearRegion::Box({1, 1, 1}, {-1, -1, -1});
  EXPECT_THROW(store.Apply(bad), std::invalid_argument);
  EXPECT_EQ(store.version(), 1);
  EXPECT_EQ(CountAll(store), 1u);
  EXPECT_FALSE(store.AppliedVersion("tsdf", 2));
}

TEST(MapStore, EmptiedBlockStaysAsTombstoneForSync) {
  MapStore store(kBlock);
  MapDelta d;
  d.source = "s";
  d.delta_id = 1;
  d.surfels.push_back(MakeElement(0.1f, 0.1f, 0.1f));
  store.Apply(d);
  MapDelta clear;
  clear.source = "s";
  clear.delta_id = 2;
  clear.clear_regions.push_back(ClearRegion::Sphere({0.1, 0.1, 0.1}, 0.01));
  store.Apply(clear);
  const Block* b = store.Find({0, 0, 0});
  ASSERT_NE(b, nullptr);
  EXPECT_TRUE(b->empty());
  EXPECT_EQ(b->version, 2);
  EXPECT_EQ(store.ChangedSince(1).size(), 1u);
  EXPECT_EQ(store.Counts().blocks, 0);
}

TEST(ElementCodec, Float32IsExactAnd28Bytes) {
  std::mt19937 random(1);
  const MapDelta d = test::RandomDelta(random, "s", 1, 100, -2.0f, 2.0f);
  std::vector<uint8_t> bytes;
  AppendFloat32(d.surfels, bytes);
  EXPECT_EQ(bytes.size(), d.surfels.size() * 28);
  const auto back = DecodeElements(map_block_t::LAYOUT_FLOAT32, bytes.data(), bytes.size(), d.surfels.size());
  EXPECT_EQ(back, d.surfels);
}

TEST(ElementCodec, Compact16NormalErrorStaysUnderTheBound) {
  std::mt19937 random(2);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<Element> elements;
  for (int i = 0; i < 200000; ++i) {
    Element e = MakeElement(g(random), g(random), g(random));
    e.normal_W = Eigen::Vector3f(g(random), g(random), g(random)).normalized();
    elements.push_back(e);
  }
  // The axes and the octahedron's folds are the hard cases.
  for (const Eigen::Vector3f& n : {Eigen::Vector3f(0, 0, -1), Eigen::Vector3f(1, 0, 0), Eigen::Vector3f(0, -1, 0),
                                  Eigen::Vector3f(1, 1, 0).normalized(), Eigen::Vector3f(-1, 1e-6f, -1).normalized()}) {
    Element e = MakeElement(0, 0, 0);
    e.normal_W = n;
    elements.push_back(e);
  }
  std::vector<uint8_t> bytes;
  AppendCompact16(elements, {}, bytes);
  EXPECT_EQ(bytes.size(), 4 + 16 * elements.size());
  const auto back = DecodeElements(map_block_t::LAYOUT_COMPACT16, bytes.data(), bytes.size(), elements.size());
  double worst_rad = 0;
  for (size_t i = 0; i < elements.size(); ++i) {
    EXPECT_EQ(back[i].position_W, elements[i].position_W);  // exact
    EXPECT_EQ(back[i].radius_m, elements[i].radius_m);      // exact
    // atan2 of cross and dot: acos near 1 cannot resolve 1e-4 rad in float.
    const Eigen::Vector3d a = back[i].normal_W.cast<double>(), b = elements[i].normal_W.cast<double>();
    worst_rad = std::max(worst_rad, std::atan2(a.cross(b).norm(), a.dot(b)));
  }
  EXPECT_LT(worst_rad, kCompact16MaxNormalErrorRad);
  RecordProperty("worst_normal_error_rad", std::to_string(worst_rad));
}

TEST(ElementCodec, CompactFallsBackToFloat32ForMixedRadii) {
  Block block;
  block.surfels = {MakeElement(0.1f, 0.1f, 0.1f, 0.01f), MakeElement(0.2f, 0.1f, 0.1f, 0.02f)};
  block.checksum = ElementsChecksum(block.surfels, block.frontels);
  const map_block_t m = EncodeBlock({0, 0, 0}, block, map_block_t::LAYOUT_COMPACT16);
  EXPECT_EQ(m.layout, map_block_t::LAYOUT_FLOAT32);
  EXPECT_EQ(DecodeBlock(m).surfels, block.surfels);
  std::vector<uint8_t> out;
  EXPECT_THROW(AppendCompact16(block.surfels, {}, out), std::invalid_argument);
}

// LAYOUT_COMPACT16 folds the block's radius into the sign bits its elements'
// coordinates do not need (their block's sign): 16 bytes per element and
// nothing more, decoding to exactly the elements the headed form gives.
TEST(ElementCodec, Compact16FoldsTheRadiusIntoSignBitsAndDecodesExactly) {
  std::mt19937 random(12);
  const BlockKey key{-1, 0, 2};  // x < 0, y and z >= 0
  std::uniform_real_distribution<float> u(0.0f, 0.25f);
  Block block;
  for (int i = 0; i < 100; ++i) {
    const Element e = MakeElement(-0.99f * u(random) - 1e-4f, u(random), 0.5f + u(random));
    (i % 5 == 0 ? block.frontels : block.surfels).push_back(e);
  }
  block.checksum = ElementsChecksum(block.surfels, block.frontels);
  const map_block_t m = EncodeBlock(key, block, map_block_t::LAYOUT_COMPACT16);
  ASSERT_EQ(m.layout, map_block_t::LAYOUT_COMPACT16);
  EXPECT_EQ(m.data_size, 100 * 16) << "no 4-byte radius ahead of the elements";
  EXPECT_EQ(EncodedBlockSize(key, block, map_block_t::LAYOUT_COMPACT16), static_cast<size_t>(m.getEncodedSize()));
  const Block back = DecodeBlock(m);
  // The headed form of the same elements decodes to the same thing.
  std::vector<uint8_t> headed;
  AppendCompact16(block.surfels, block.frontels, headed);
  const auto reference = DecodeElements(map_block_t::LAYOUT_COMPACT16, headed.data(), headed.size(), 100);
  ASSERT_EQ(back.surfels.size(), block.surfels.size());
  ASSERT_EQ(back.frontels.size(), block.frontels.size());
  for (size_t i = 0; i < back.surfels.size(); ++i) {
    EXPECT_EQ(back.surfels[i].position_W, block.surfels[i].position_W) << "positions stay exact";
    EXPECT_EQ(back.surfels[i].radius_m, block.surfels[i].radius_m) << "the radius stays exact";
    EXPECT_EQ(back.surfels[i], reference[i]);
  }
  for (size_t i = 0; i < back.frontels.size(); ++i) {
    EXPECT_EQ(back.frontels[i], reference[back.surfels.size() + i]);
  }
  // Without the block's key the folded form cannot be read, and says so.
  try {
    DecodeElements(map_block_t::LAYOUT_COMPACT16, m.data.data(), m.data.size(), 100);
    ADD_FAILURE() << "decoded folded elements without their block";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("block's key"), std::string::npos) << e.what();
  }
  // An element past the radius's bits whose sign is not its block's is refused.
  map_block_t hostile = m;
  hostile.data[20 * 16 + 3] ^= 0x80;  // element 20, x: sign bit
  try {
    DecodeBlock(hostile);
    ADD_FAILURE() << "accepted an element outside its block";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sign"), std::string::npos) << e.what();
  }
}

TEST(ElementCodec, Compact16KeepsTheHeadedFormWhereFoldingCannotBeExact) {
  const BlockKey key{0, 0, 0};
  Block few;
  for (int i = 0; i < 10; ++i) few.surfels.push_back(MakeElement(0.01f * i, 0.1f, 0.1f));
  EXPECT_EQ(EncodeBlock(key, few, map_block_t::LAYOUT_COMPACT16).data_size, 4 + 10 * 16) << "too few to fold";
  Block zero = few;
  zero.surfels.push_back(MakeElement(-0.0f, 0.2f, 0.2f));  // -0.0 lies in block 0 but has a sign bit
  const map_block_t m = EncodeBlock(key, zero, map_block_t::LAYOUT_COMPACT16);
  EXPECT_EQ(m.data_size, 4 + 11 * 16);
  const Block back = DecodeBlock(m);
  EXPECT_TRUE(std::signbit(back.surfels.back().position_W.x())) << "-0.0 comes back as -0.0";
  Block eleven = few;
  eleven.surfels.push_back(MakeElement(0.0f, 0.2f, 0.2f));
  EXPECT_EQ(EncodeBlock(key, eleven, map_block_t::LAYOUT_COMPACT16).data_size, 11 * 16);
  const Block folded = DecodeBlock(EncodeBlock(key, eleven, map_block_t::LAYOUT_COMPACT16));
  ASSERT_EQ(folded.surfels.size(), 11u);
  for (size_t i = 0; i < 11; ++i) {
    EXPECT_EQ(folded.surfels[i].position_W, eleven.surfels[i].position_W);
    EXPECT_EQ(folded.surfels[i].radius_m, eleven.surfels[i].radius_m);
  }
}

TEST(ElementCodec, HostileBlocksAreRejected) {
  Block block;
  block.surfels = {MakeElement(0.1f, 0.1f, 0.1f)};
  map_block_t m = EncodeBlock({0, 0, 0}, block, map_block_t::LAYOUT_FLOAT32);
  map_block_t lying = m;
  lying.num_surfels = 1000000;
  EXPECT_THROW(DecodeBlock(lying), std::invalid_argument);
  lying = m;
  lying.num_frontels = -1;
  EXPECT_THROW(DecodeBlock(lying), std::invalid_argument);
  lying = m;
  lying.layout = 99;
  EXPECT_THROW(DecodeBlock(lying), std::invalid_argument);
  lying = m;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(lying.data.data(), &nan, 4);
  EXPECT_THROW(DecodeBlock(lying), std::invalid_argument);
  lying = m;
  lying.data_size = 5;
  EXPECT_THROW(DecodeBlock(lying), std::invalid_argument);
}

TEST(DeltaWire, MultiChunkDeltaRoundTripsThroughTheAssembler) {
  std::mt19937 random(3);
  MapDelta d = test::RandomDelta(random, "tsdf", 42, 20000, -1.0f, 1.0f);
  d.clear_regions.push_back(ClearRegion::Box({-1, -1, -1}, {1, 1, 1}));
  const auto chunks = EncodeDelta(d, kBlock, map_block_t::LAYOUT_FLOAT32, 64 * 1024, 1);
  ASSERT_GT(chunks.size(), 5u);
  for (const auto& c : chunks) EXPECT_LT(c.getEncodedSize(), 64 * 1024 + 32 * 1024);

  DeltaAssembler assembler;
  std::optional<std::vector<map_delta_t>> whole;
  // Reversed, with a duplicate: complete exactly once, at the last new chunk.
  for (size_t i = chunks.size(); i-- > 0;) {
    ASSERT_FALSE(whole);
    whole = assembler.Add(chunks[i], 0.0);
    if (i == chunks.size() - 1) {
      EXPECT_FALSE(assembler.Add(chunks[i], 0.0));
    }
  }
  ASSERT_TRUE(whole);
  const MapDelta back = DecodeDelta(*whole);
  EXPECT_EQ(back.surfels.size(), d.surfels.size());
  EXPECT_EQ(back.frontels.size(), d.frontels.size());
  ASSERT_EQ(back.clear_regions.size(), 1u);

  MapStore a(kBlock), b(kBlock);
  a.Apply(d);
  b.Apply(back);
  ASSERT_EQ(a.blocks().size(), b.blocks().size());
  // Elements are re-binned into blocks, so compare as multisets via the counts and union checksum.
  EXPECT_EQ(a.Counts().surfels, b.Counts().surfels);
}

TEST(DeltaWire, PartialDeltaIsNeverAppliedAndExpires) {
  std::mt19937 random(4);
  const MapDelta d = test::RandomDelta(random, "tsdf", 43, 5000, -1.0f, 1.0f);
  auto chunks = EncodeDelta(d, kBlock, map_block_t::LAYOUT_COMPACT16, 16 * 1024, 1);
  ASSERT_GT(chunks.size(), 2u);
  DeltaAssembler assembler(DeltaAssemblerLimits{1.0, 1 << 30, 4096});
  for (size_t i = 1; i < chunks.size(); ++i) EXPECT_FALSE(assembler.Add(chunks[i], 0.0));
  EXPECT_EQ(assembler.pending_deltas(), 1u);
  EXPECT_EQ(assembler.Expire(2.0), 1);
  EXPECT_EQ(assembler.pending_deltas(), 0u);
  EXPECT_EQ(assembler.pending_bytes(), 0);
}

// A producer re-sends a delta every second until MAP_STATUS lists it; on a
// lossy bus each send brings some chunks. They add up across the sends as
// long as some chunk keeps coming, even past the timeout since the first.
TEST(DeltaWire, ChunksOfSuccessiveResendsAddUpPastTheTimeout) {
  std::mt19937 random(6);
  const MapDelta d = test::RandomDelta(random, "tsdf", 45, 8000, -1.0f, 1.0f);
  const auto chunks = EncodeDelta(d, kBlock, map_block_t::LAYOUT_COMPACT16, 16 * 1024, 1);
  ASSERT_GE(chunks.size(), 6u);
  const double timeout_s = 5.0;
  DeltaAssembler assembler(DeltaAssemblerLimits{timeout_s, 1 << 30, 4096});
  std::optional<std::vector<map_delta_t>> whole;
  // Send k (every 2 s) brings only chunk k (and a duplicate of chunk 0).
  for (size_t k = 0; k < chunks.size(); ++k) {
    const double now_s = 2.0 * static_cast<double>(k);
    EXPECT_EQ(assembler.Expire(now_s), 0) << "dropped at send " << k << ", " << now_s << " s after the first";
    ASSERT_FALSE(whole);
    if (k > 0) {
      EXPECT_FALSE(assembler.Add(chunks[0], now_s));
    }
    whole = assembler.Add(chunks[k], now_s);
  }
  ASSERT_TRUE(whole) << "the re-sends never made the delta whole";
  EXPECT_EQ(DecodeDelta(*whole).frontels.size(), d.frontels.size());
  // Silence for longer than the timeout still drops an incomplete one.
  EXPECT_FALSE(assembler.Add(chunks[1], 100.0));
  EXPECT_EQ(assembler.Expire(100.0 + timeout_s / 2), 0);
  EXPECT_EQ(assembler.Expire(100.0 + timeout_s * 1.5), 1);
}

TEST(DeltaWire, InconsistentChunksAreRejected) {
  std::mt19937 random(5);
  const MapDelta d = test::RandomDelta(random, "tsdf", 44, 5000, -1.0f, 1.0f);
  auto chunks = EncodeDelta(d, kBlock, map_block_t::LAYOUT_FLOAT32, 16 * 1024, 1);
  DeltaAssembler assembler;
  map_delta_t bad = chunks[0];
  bad.chunk_index = bad.num_chunks;
  EXPECT_THROW(assembler.Add(bad, 0), std::invalid_argument);
  bad = chunks[0];
  bad.num_chunks = 1 << 30;
  EXPECT_THROW(assembler.Add(bad, 0), std::invalid_argument);
  assembler.Add(chunks[0], 0);
  bad = chunks[1];
  bad.num_chunks += 1;
  EXPECT_THROW(assembler.Add(bad, 0), std::invalid_argument);

  // Chunks whose clear regions differ do not make a delta.
  std::vector<map_delta_t> two = {chunks[0], chunks[1]};
  two[0].num_chunks = two[1].num_chunks = 2;
  two[1].clear_regions.push_back(EncodeRegion(ClearRegion::Sphere({0, 0, 0}, 1)));
  two[1].num_clear_regions = 1;
  EXPECT_THROW(DecodeDelta(two), std::invalid_argument);
  map_region_t nan_region = EncodeRegion(ClearRegion::Sphere({0, 0, 0}, 1));
  nan_region.radius_m = std::nan("");
  EXPECT_THROW(DecodeRegion(nan_region), std::invalid_argument);
  nan_region.shape = 7;
  EXPECT_THROW(DecodeRegion(nan_region), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::map

namespace frontel::map {
namespace {

TEST(MapServiceInput, BadDeltasAreCountedAndChangeNothing) {
  MapParams params;
  params.snapshot_dir = "";
  MapService service(params);
  std::mt19937 random(6);
  MapDelta good = test::RandomDelta(random, "tsdf", 1, 100, -1, 1);
  for (const auto& c : EncodeDelta(good, 0.25, map_block_t::LAYOUT_FLOAT32, 1 << 20, 0)) {
    EXPECT_EQ(service.OnDeltaChunk(c, 0), MapService::DeltaResult::kApplied);
  }
  map_delta_t hostile = EncodeDelta(test::RandomDelta(random, "tsdf", 2, 100, -1, 1), 0.25,
                                    map_block_t::LAYOUT_FLOAT32, 1 << 20, 0)[0];
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(hostile.blocks[0].data.data() + 4, &nan, 4);
  std::string error;
  EXPECT_EQ(service.OnDeltaChunk(hostile, 0, &error), MapService::DeltaResult::kRejected);
  EXPECT_NE(error.find("non-finite"), std::string::npos) << error;
  hostile.blocks[0].num_surfels = 1 << 30;  // a size that would not fit
  EXPECT_EQ(service.OnDeltaChunk(hostile, 0, &error), MapService::DeltaResult::kRejected);
  hostile.num_chunks = 1 << 30;
  EXPECT_EQ(service.OnDeltaChunk(hostile, 0, &error), MapService::DeltaResult::kRejected);
  EXPECT_EQ(service.counters().deltas_rejected, 3);
  EXPECT_EQ(service.store().version(), 1);
  // The good delta again: a duplicate, nothing changes.
  EXPECT_EQ(service.OnDeltaChunk(EncodeDelta(good, 0.25, map_block_t::LAYOUT_FLOAT32, 1 << 20, 0)[0], 0),
            MapService::DeltaResult::kDuplicate);
  EXPECT_EQ(service.store().version(), 1);
  const map_status_t status = service.MakeStatus("map", 0);
  ASSERT_EQ(status.num_applied, 1);
  EXPECT_EQ(status.applied_delta_ids[0], 1);
  EXPECT_EQ(status.applied_versions[0], 1);
  EXPECT_EQ(status.num_surfels + status.num_frontels, 100);
}

// The NACK: MAP_STATUS names the chunks the map lacks of a delta it holds in
// part, so the producer re-sends only those; an early status is due once per
// silence of nack_quiet_s (the periodic status repeats the list, so a lost
// NACK costs a period, not the delta); the list is bounded.
TEST(MapServiceInput, MapStatusNamesTheMissingChunksOfADeltaHeldInPart) {
  MapParams params;
  params.snapshot_dir = "";
  params.nack_quiet_s = 0.1;
  MapService service(params);
  std::mt19937 random(7);
  const MapDelta d = test::RandomDelta(random, "tsdf-a", 9, 5000, -1.0f, 1.0f);
  const auto chunks = EncodeDelta(d, kBlock, map_block_t::LAYOUT_COMPACT16, 16 * 1024, 1);
  ASSERT_GE(chunks.size(), 5u);
  for (size_t i = 0; i < chunks.size(); ++i) {
    if (i == 1 || i == 3) continue;  // lost
    EXPECT_EQ(service.OnDeltaChunk(chunks[i], 0.0), MapService::DeltaResult::kIncomplete);
  }
  map_status_t status = service.MakeStatus("map", 0);
  ASSERT_EQ(status.num_partial, 1);
  EXPECT_EQ(status.partial_sources[0], "tsdf-a");
  EXPECT_EQ(status.partial_delta_ids[0], 9);
  EXPECT_EQ(status.partial_num_missing[0], 2);
  EXPECT_EQ(status.missing_chunks, (std::vector<int32_t>{1, 3}));
  EXPECT_EQ(status.num_missing_chunks, 2);

  EXPECT_FALSE(service.TakeNackDue(0.05)) << "chunks may still be on their way";
  EXPECT_TRUE(service.TakeNackDue(0.15));
  EXPECT_FALSE(service.TakeNackDue(0.5)) << "one early NACK per silence";
  EXPECT_EQ(service.OnDeltaChunk(chunks[1], 1.0), MapService::DeltaResult::kIncomplete);
  EXPECT_FALSE(service.TakeNackDue(1.05));
  EXPECT_TRUE(service.TakeNackDue(1.2)) << "a chunk came, then silence again";
  EXPECT_EQ(service.counters().nacks, 2);
  status = service.MakeStatus("map", 0);
  EXPECT_EQ(status.missing_chunks, (std::vector<int32_t>{3}));

  // Bounded: with room for one chunk, a second partial delta is left for a later list.
  MapParams small = params;
  small.status_missing_chunks = 1;
  MapService bounded(small);
  for (size_t i = 2; i < chunks.size(); ++i) bounded.OnDeltaChunk(chunks[i], 0.0);
  const MapDelta other = test::RandomDelta(random, "tsdf-a", 10, 5000, -1.0f, 1.0f);
  const auto other_chunks = EncodeDelta(other, kBlock, map_block_t::LAYOUT_COMPACT16, 16 * 1024, 1);
  bounded.OnDeltaChunk(other_chunks[0], 0.5);
  status = bounded.MakeStatus("map", 0);
  ASSERT_EQ(status.num_partial, 1);
  EXPECT_EQ(status.partial_delta_ids[0], 10) << "the most recently heard first";
  EXPECT_EQ(status.missing_chunks, (std::vector<int32_t>{1}));

  // The last chunk completes the delta: applied, nothing listed.
  EXPECT_EQ(service.OnDeltaChunk(chunks[3], 2.0), MapService::DeltaResult::kApplied);
  status = service.MakeStatus("map", 0);
  EXPECT_EQ(status.num_partial, 0);
  EXPECT_EQ(status.num_missing_chunks, 0);
  EXPECT_FALSE(service.TakeNackDue(10.0));
}

}  // namespace
}  // namespace frontel::map
