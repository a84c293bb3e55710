// Splitting and reassembly of large payloads, alone and over the bus (memq).

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "frontel/bus/chunking.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/pose_t.hpp"
#include "support/alloc_counter.h"

namespace frontel {
namespace {

std::vector<uint8_t> RandomBytes(size_t n, uint32_t seed) {
  std::mt19937 random(seed);
  std::vector<uint8_t> bytes(n);
  for (auto& b : bytes) b = static_cast<uint8_t>(random());
  return bytes;
}

TEST(Chunking, SplitsUnderTheLimitAndReassemblesInAnyOrder) {
  const auto payload = RandomBytes(1'000'003, 1);
  auto chunks = SplitPayload(payload, 42, "me", 7, 65536, 0);
  ASSERT_EQ(chunks.size(), 16u);
  for (const auto& c : chunks) EXPECT_LE(c.data_size, 65536);
  std::mt19937 random(2);
  std::shuffle(chunks.begin(), chunks.end(), random);
  Reassembler reassembler;
  std::optional<Reassembler::Payload> done;
  for (size_t i = 0; i < chunks.size(); ++i) {
    done = reassembler.Add(chunks[i], 0.0);
    if (i + 1 < chunks.size()) {
      EXPECT_FALSE(done);
      reassembler.Add(chunks[i], 0.0);  // duplicates change nothing
    }
  }
  ASSERT_TRUE(done);
  EXPECT_EQ(done->bytes, payload);
  EXPECT_EQ(done->type_fingerprint, 42);
  EXPECT_EQ(reassembler.pending_payloads(), 0u);
  EXPECT_EQ(reassembler.pending_bytes(), 0);
  // A late duplicate of a delivered payload is not delivered again.
  EXPECT_FALSE(reassembler.Add(chunks[0], 0.0));
  EXPECT_EQ(reassembler.pending_payloads(), 0u);
}

TEST(Chunking, EmptyPayloadIsOneChunk) {
  const auto chunks = SplitPayload({}, 1, "me", 1, 100, 0);
  ASSERT_EQ(chunks.size(), 1u);
  Reassembler reassembler;
  const auto done = reassembler.Add(chunks[0], 0);
  ASSERT_TRUE(done);
  EXPECT_TRUE(done->bytes.empty());
}

TEST(Chunking, IncompletePayloadsExpire) {
  const auto chunks = SplitPayload(RandomBytes(1000, 3), 1, "me", 1, 100, 0);
  Reassembler reassembler(ReassemblerLimits{1.0, 1 << 20, 1 << 20});
  for (size_t i = 1; i < chunks.size(); ++i) reassembler.Add(chunks[i], 10.0);
  EXPECT_EQ(reassembler.Expire(10.5), 0);
  EXPECT_EQ(reassembler.Expire(11.5), 1);
  EXPECT_EQ(reassembler.dropped(), 1);
  EXPECT_EQ(reassembler.pending_bytes(), 0);
}

TEST(Chunking, MemoryCapDropsTheOldest) {
  Reassembler reassembler(ReassemblerLimits{10.0, 1 << 20, 2500});
  for (int id = 1; id <= 3; ++id) {
    const auto chunks = SplitPayload(RandomBytes(1000, id), 1, "me", id, 100, 0);
    reassembler.Add(chunks[0], id);  // only the first piece of each
  }
  EXPECT_EQ(reassembler.pending_payloads(), 2u);
  EXPECT_EQ(reassembler.dropped(), 1);
  EXPECT_LE(reassembler.pending_bytes(), 2500);
}

TEST(Chunking, RejectsInconsistentChunks) {
  Reassembler reassembler(ReassemblerLimits{1.0, 4096, 1 << 20});
  const auto chunks = SplitPayload(RandomBytes(1000, 4), 1, "me", 1, 100, 0);
  chunk_t c = chunks[2];
  c.chunk_index = c.num_chunks;
  EXPECT_THROW(reassembler.Add(c, 0), std::invalid_argument);
  c = chunks[2];
  c.offset = 950;  // runs past the end
  EXPECT_THROW(reassembler.Add(c, 0), std::invalid_argument);
  c = chunks[2];
  c.data_size = 99;  // disagrees with the data
  EXPECT_THROW(reassembler.Add(c, 0), std::invalid_argument);
  c = chunks[2];
  c.payload_size = 1 << 30;  // over the limit
  EXPECT_THROW(reassembler.Add(c, 0), std::invalid_argument);
  c = chunks[2];
  c.num_chunks = 0;
  EXPECT_THROW(reassembler.Add(c, 0), std::invalid_argument);
  reassembler.Add(chunks[0], 0);
  c = chunks[1];
  c.type_fingerprint = 2;  // disagrees with the first chunk
  EXPECT_THROW(reassembler.Add(c, 0), std::invalid_argument);
  EXPECT_EQ(reassembler.pending_payloads(), 1u);
}

TEST(Chunking, AClaimedSizeAllocatesNothingBeforeItsBytesArrive) {
  const ReassemblerLimits limits{10.0, 256 << 20, 512 << 20};
  Reassembler reassembler(limits);
  chunk_t c = SplitPayload(RandomBytes(100, 6), 1, "me", 1, 100, 0)[0];
  c.payload_size = limits.max_payload_bytes;  // a 100-byte chunk claiming 256 MiB in 2^20 chunks
  c.num_chunks = 1 << 20;
  uint64_t requested = 0;
  {
    test::CountAllocations count;
    EXPECT_FALSE(reassembler.Add(c, 0).has_value());
    requested = count.requested();
  }
  EXPECT_LT(requested, uint64_t{1} << 20) << "bytes requested for a 100-byte chunk";
  EXPECT_EQ(reassembler.pending_bytes(), limits.max_payload_bytes) << "the cap still counts the claim";
}

TEST(Chunking, ChunksThatDoNotTileTheirPayloadAreRefused) {
  Reassembler reassembler(ReassemblerLimits{1.0, 4096, 1 << 20});
  auto chunks = SplitPayload(RandomBytes(1000, 7), 1, "me", 1, 100, 0);
  chunks[3].offset = chunks[2].offset;  // two pieces at one place, a gap after them
  for (size_t i = 0; i + 1 < chunks.size(); ++i) EXPECT_FALSE(reassembler.Add(chunks[i], 0).has_value());
  EXPECT_THROW(reassembler.Add(chunks.back(), 0), std::invalid_argument);
  EXPECT_EQ(reassembler.pending_payloads(), 0u) << "the broken payload is forgotten";
}

depth_frame_t BigFrame() {
  depth_frame_t frame{};
  frame.frame_id = 99;
  frame.X_WC.orientation[0] = 1;
  frame.image.data = RandomBytes(640 * 480 * 2, 5);
  frame.image.data_size = static_cast<int32_t>(frame.image.data.size());
  return frame;
}

TEST(ChunkedBus, PayloadOverTheLimitArrivesWhole) {
  Bus bus("memq://");
  std::vector<depth_frame_t> got;
  ChunkedSubscriber<depth_frame_t> subscriber(bus, "BIG", ReassemblerLimits{},
                                              [&](const depth_frame_t& m, const std::string& sender) {
                                                EXPECT_EQ(sender, "tester");
                                                got.push_back(m);
                                              });
  ChunkedPublisher publisher(bus, "tester", 65536);
  const depth_frame_t frame = BigFrame();
  EXPECT_EQ(publisher.Publish("BIG", frame), 10);
  EXPECT_TRUE(bus.SpinUntil([&] { return !got.empty(); }, 1.0));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].frame_id, 99);
  EXPECT_EQ(got[0].image.data, frame.image.data);
  EXPECT_EQ(bus.counters().bad, 0);
}

TEST(ChunkedBus, WrongTypeAndLostPiecesAreCounted) {
  Bus bus("memq://");
  int got = 0;
  ChunkedSubscriber<depth_frame_t> subscriber(bus, "BIG", ReassemblerLimits{0.05, 1 << 24, 1 << 26},
                                              [&](const depth_frame_t&, const std::string&) { ++got; });
  ChunkedPublisher publisher(bus, "tester", 65536);
  publisher.Publish("BIG", pose_t());  // a whole payload of another type
  // A payload with one piece lost.
  std::vector<uint8_t> bytes(BigFrame().getEncodedSize());
  BigFrame().encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  auto chunks = SplitPayload(bytes, depth_frame_t::getHash(), "tester", 1000, 65536, 0);
  chunks.erase(chunks.begin() + 3);
  for (const auto& c : chunks) bus.Publish("BIG", c);
  bus.SpinFor(0.5);
  EXPECT_EQ(got, 0);
  EXPECT_EQ(bus.counters().bad, 1);
  EXPECT_EQ(bus.counters().dropped, 1);
}

}  // namespace
}  // namespace frontel
