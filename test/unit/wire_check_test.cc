// Bounded decoding (lcmtypes/wire): for every LCM type of both packages, the
// generated pre-decode check accepts what LCM encodes and, through the bus
// guard, refuses lying counts and string lengths (2^31-1, negative, one more
// than the bytes hold, nested, all at once) with less than 1 MiB requested
// from the allocator; random byte flips never crash and never ask for more.

#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/common/log.h"
#include "frontel/wire_types.hpp"
#include "procman_lcm/wire_types.hpp"
#include "support/alloc_counter.h"

namespace frontel {
namespace {

using test::CountAllocations;
using wire::Site;

constexpr uint64_t kMaxExtraBytes = 1 << 20;  // the bound every hostile message must stay under
constexpr int kFuzzMutationsPerType = 3000;
constexpr uint32_t kFuzzSeed = 15;

// Quiet the guard's per-message warning: these tests send thousands.
class QuietLog {
 public:
  QuietLog() : saved_(log::GetLevel()) { log::SetLevel(log::Level::kError); }
  ~QuietLog() { log::SetLevel(saved_); }

 private:
  log::Level saved_;
};

void PutBigEndian(std::vector<uint8_t>& bytes, size_t offset, int width, int64_t value) {
  for (int i = 0; i < width; ++i) {
    bytes[offset + static_cast<size_t>(i)] = static_cast<uint8_t>(static_cast<uint64_t>(value) >> (8 * (width - 1 - i)));
  }
}

int64_t MaxOfWidth(int width) { return width >= 8 ? std::numeric_limits<int64_t>::max() : (int64_t{1} << (8 * width - 1)) - 1; }
int64_t MinOfWidth(int width) { return width >= 8 ? std::numeric_limits<int64_t>::min() : -(int64_t{1} << (8 * width - 1)); }

template <class Msg>
std::vector<Site> SitesOf(const std::vector<uint8_t>& bytes) {
  std::vector<Site> sites;
  std::string error;
  EXPECT_TRUE(wire::CheckEncoded<Msg>(bytes.data(), bytes.size(), &error, &sites)) << error;
  return sites;
}

/// Runs the bus guard on `bytes`; returns whether it accepted them and the
/// bytes the guard and LCM's decoder requested.
template <class Msg>
bool GuardDecode(Bus& bus, const std::vector<uint8_t>& bytes, uint64_t* requested) {
  Msg msg{};
  bool ok = false;
  {
    CountAllocations count;
    ok = bus.Decode(bytes.data(), bytes.size(), "TEST", msg);
    *requested = count.requested();
  }
  return ok;
}

// The lies of one count or string length, as values of its field width.
std::vector<int64_t> Lies(const Site& site) {
  const int64_t beyond = static_cast<int64_t>(std::min<uint64_t>(site.remaining + 1, MaxOfWidth(site.width)));
  std::vector<int64_t> lies{MaxOfWidth(site.width), -1, MinOfWidth(site.width), beyond};
  if (site.width >= 4) lies.push_back(std::numeric_limits<int32_t>::max());
  if (site.kind == Site::Kind::kStringLength) lies.push_back(0);  // no room for the NUL
  return lies;
}

template <class Msg>
void CheckType() {
  const std::string name = Msg::getTypeName();
  SCOPED_TRACE(name);
  QuietLog quiet;
  Bus bus("memq://");

  // Valid messages: LCM's own decoder agrees with the sample encoder, and the
  // check and the guard accept them (the check without allocating).
  for (int64_t n : {0, 1, 2, 3}) {
    const std::vector<uint8_t> bytes = wire::EncodeSample<Msg>(n);
    Msg decoded{};
    ASSERT_EQ(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()))
        << "sample n=" << n;
    std::vector<uint8_t> again(static_cast<size_t>(decoded.getEncodedSize()));
    decoded.encode(again.data(), 0, static_cast<int>(again.size()));
    EXPECT_EQ(again, bytes) << "sample n=" << n;
    std::string error;
    {
      CountAllocations count;
      EXPECT_TRUE(wire::CheckEncoded<Msg>(bytes.data(), bytes.size(), &error)) << error;
      EXPECT_EQ(count.requested(), 0u) << "the check allocated on a valid message";
    }
    uint64_t requested = 0;
    EXPECT_TRUE(GuardDecode<Msg>(bus, bytes, &requested)) << bus.counters().last_error;
  }
  // The minimum size is that of LCM's encoding of an empty message.
  EXPECT_EQ(static_cast<uint64_t>(Msg{}.getEncodedSize()), 8 + wire::WireCheck<Msg>::kMinSize);

  const std::vector<uint8_t> valid = wire::EncodeSample<Msg>(2);
  const std::vector<Site> sites = SitesOf<Msg>(valid);
  int64_t bad_before = bus.counters().bad;
  int rejected = 0;
  for (const Site& site : sites) {
    for (int64_t lie : Lies(site)) {
      std::vector<uint8_t> bytes = valid;
      PutBigEndian(bytes, site.offset, site.width, lie);
      uint64_t requested = 0;
      EXPECT_FALSE(GuardDecode<Msg>(bus, bytes, &requested)) << site.path << " = " << lie;
      EXPECT_LT(requested, kMaxExtraBytes) << site.path << " = " << lie << " asked for " << requested << " bytes";
      ++rejected;
    }
  }
  // Every count at its largest at once.
  {
    std::vector<uint8_t> bytes = valid;
    int counts = 0;
    for (const Site& site : sites) {
      if (site.kind != Site::Kind::kCount) continue;
      PutBigEndian(bytes, site.offset, site.width, std::min<int64_t>(MaxOfWidth(site.width), INT32_MAX));
      ++counts;
    }
    if (counts > 0) {
      uint64_t requested = 0;
      EXPECT_FALSE(GuardDecode<Msg>(bus, bytes, &requested)) << "every count 2^31-1";
      EXPECT_LT(requested, kMaxExtraBytes) << "every count 2^31-1: asked for " << requested << " bytes";
      ++rejected;
    }
  }
  // Truncated by one byte and one trailing byte.
  for (const auto& bytes : {std::vector<uint8_t>(valid.begin(), valid.end() - 1),
                            [&] { auto b = valid; b.push_back(0); return b; }()}) {
    uint64_t requested = 0;
    EXPECT_FALSE(GuardDecode<Msg>(bus, bytes, &requested));
    ++rejected;
  }
  // Each refusal is counted by the guard, with the reason.
  EXPECT_EQ(bus.counters().bad - bad_before, rejected);
  if (!sites.empty()) {
    EXPECT_NE(bus.counters().last_error.find(name), std::string::npos);
  }
}

template <class Tuple, size_t... I>
void CheckAll(std::index_sequence<I...>) {
  (CheckType<std::tuple_element_t<I, Tuple>>(), ...);
}

TEST(WireCheck, EveryFrontelTypeRefusesLyingCountsWithoutAllocating) {
  CheckAll<wire::frontel_types>(std::make_index_sequence<std::tuple_size_v<wire::frontel_types>>());
}

TEST(WireCheck, EveryProcmanTypeRefusesLyingCountsWithoutAllocating) {
  CheckAll<wire::procman_lcm_types>(std::make_index_sequence<std::tuple_size_v<wire::procman_lcm_types>>());
}

TEST(WireCheck, SitesReachIntoNestedStructs) {
  // map_delta_t's blocks carry their own counts: a lie there is seen too.
  const auto sites = SitesOf<map_delta_t>(wire::EncodeSample<map_delta_t>(2));
  std::vector<std::string> paths;
  for (const Site& s : sites) paths.push_back(s.path);
  EXPECT_NE(std::find(paths.begin(), paths.end(), "map_delta_t.blocks[1].data_size"), paths.end());
  EXPECT_NE(std::find(paths.begin(), paths.end(), "map_delta_t.num_blocks"), paths.end());
  const auto orders = SitesOf<procman_lcm::orders_t>(wire::EncodeSample<procman_lcm::orders_t>(2));
  paths.clear();
  for (const Site& s : orders) paths.push_back(s.path);
  EXPECT_NE(std::find(paths.begin(), paths.end(), "orders_t.cmds[1].cmd.exec_str"), paths.end());
}

// The measurement: a 65-byte MAP_STATUS claiming 2^27 applied deltas
// drove a decoder to 1 GiB; now it is refused, naming the field, for nothing.
TEST(WireCheck, MapStatusClaimingTwoToThe27DeltasIsRefusedForNothing) {
  QuietLog quiet;
  Bus bus("memq://");
  map_status_t status{};
  std::vector<uint8_t> bytes(static_cast<size_t>(status.getEncodedSize()));
  status.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  ASSERT_EQ(bytes.size(), 85u);  // 65 then, + map_digest, num_stale, num_partial and num_missing_chunks
  // num_applied, before map_digest, num_stale, num_partial and num_missing_chunks
  PutBigEndian(bytes, bytes.size() - 24, 4, int64_t{1} << 27);
  uint64_t requested = 0;
  EXPECT_FALSE(GuardDecode<map_status_t>(bus, bytes, &requested));
  EXPECT_LT(requested, kMaxExtraBytes);
  EXPECT_NE(bus.counters().last_error.find("map_status_t.applied_delta_ids[num_applied]: count 134217728"),
            std::string::npos)
      << bus.counters().last_error;
}

TEST(WireCheck, StringsNeedTheirNul) {
  task_command_t command{};
  command.task_file = "a.yaml";
  std::vector<uint8_t> bytes(static_cast<size_t>(command.getEncodedSize()));
  command.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  std::string error;
  EXPECT_TRUE(wire::CheckEncoded<task_command_t>(bytes.data(), bytes.size(), &error)) << error;
  bytes.back() = 'x';  // the NUL of task_file, the last field
  EXPECT_FALSE(wire::CheckEncoded<task_command_t>(bytes.data(), bytes.size(), &error));
  EXPECT_EQ(error, "task_command_t.task_file: string is not NUL-terminated (at byte 29 of 36)");
}

// Found by fuzz_bus_decode (a deputy_info_t): LCM's decoder keeps a NUL
// inside a string, its encoder cuts the string there (strlen), so a
// received string re-published (a delta's source in MAP_STATUS, a deputy id)
// made a message shorter than its getEncodedSize, which Bus::Publish refuses
// from then on. The guard refuses such strings.
TEST(WireCheck, StringsWithANulInsideAreRefused) {
  task_command_t command{};
  command.task_file = "abcdef";
  std::vector<uint8_t> bytes(static_cast<size_t>(command.getEncodedSize()));
  command.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  bytes[bytes.size() - 5] = 0;  // 'c'
  std::string error;
  EXPECT_FALSE(wire::CheckEncoded<task_command_t>(bytes.data(), bytes.size(), &error));
  EXPECT_EQ(error, "task_command_t.task_file: string has a NUL before its end (at byte 29 of 36)");
  QuietLog quiet;
  Bus bus("memq://");
  task_command_t decoded{};
  EXPECT_FALSE(bus.Decode(bytes.data(), bytes.size(), "TASK_COMMAND", decoded));
  EXPECT_EQ(bus.counters().bad, 1);
}

// Deterministic fuzzing: random flips, stores, truncations and insertions in
// valid messages of every type. Nothing crashes, nothing asks for more than
// the bound, and whatever the check accepts LCM's decoder takes exactly.
template <class Msg>
void FuzzType(uint32_t seed, int* accepted_total) {
  SCOPED_TRACE(Msg::getTypeName());
  QuietLog quiet;
  Bus bus("memq://");
  std::mt19937 random(seed);
  const std::vector<std::vector<uint8_t>> seeds{wire::EncodeSample<Msg>(1), wire::EncodeSample<Msg>(3)};
  uint64_t worst = 0;
  for (int i = 0; i < kFuzzMutationsPerType; ++i) {
    std::vector<uint8_t> bytes = seeds[static_cast<size_t>(i) % seeds.size()];
    const int edits = 1 + static_cast<int>(random() % 4);
    for (int e = 0; e < edits && !bytes.empty(); ++e) {
      // Mostly past the fingerprint: a wrong fingerprint is refused at once.
      const size_t lo = bytes.size() > 8 && random() % 10 != 0 ? 8 : 0;
      const size_t at = lo + random() % (bytes.size() - lo);
      switch (random() % 6) {
        case 0: bytes[at] ^= static_cast<uint8_t>(1u << (random() % 8)); break;
        case 1: bytes[at] = static_cast<uint8_t>(random()); break;
        case 2: bytes[at] = (random() % 2) ? 0xff : 0x7f; break;
        case 3: bytes[at] = 0x80; break;
        case 4: bytes.resize(at); break;
        default: bytes.insert(bytes.begin() + static_cast<long>(at), static_cast<uint8_t>(random())); break;
      }
    }
    uint64_t requested = 0;
    const bool ok = GuardDecode<Msg>(bus, bytes, &requested);
    worst = std::max(worst, requested);
    ASSERT_LT(requested, kMaxExtraBytes) << "mutation " << i << " asked for " << requested << " bytes";
    std::string error;
    const bool checked = wire::CheckEncoded<Msg>(bytes.data(), bytes.size(), &error);
    if (checked) {
      Msg msg{};
      EXPECT_EQ(msg.decode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()))
          << "mutation " << i << " passed the check but not LCM's decoder";
      EXPECT_TRUE(ok);
      // What the guard lets in re-encodes to the same bytes (a receiver may
      // publish what it got).
      std::vector<uint8_t> again(static_cast<size_t>(msg.getEncodedSize()));
      EXPECT_EQ(msg.encode(again.data(), 0, static_cast<int>(again.size())), static_cast<int>(again.size()))
          << "mutation " << i;
      EXPECT_EQ(again, bytes) << "mutation " << i << " does not re-encode to its bytes";
      ++*accepted_total;
    } else {
      EXPECT_FALSE(ok);
    }
  }
  EXPECT_LT(worst, kMaxExtraBytes);
}

template <class Tuple, size_t... I>
void FuzzAll(uint32_t seed, int* accepted, std::index_sequence<I...>) {
  (FuzzType<std::tuple_element_t<I, Tuple>>(seed + static_cast<uint32_t>(I), accepted), ...);
}

TEST(WireCheck, RandomByteFlipsNeverCrashOrAllocate) {
  int accepted = 0;
  FuzzAll<wire::frontel_types>(kFuzzSeed, &accepted,
                               std::make_index_sequence<std::tuple_size_v<wire::frontel_types>>());
  FuzzAll<wire::procman_lcm_types>(kFuzzSeed + 1000, &accepted,
                                   std::make_index_sequence<std::tuple_size_v<wire::procman_lcm_types>>());
  // Some mutations land in plain values and stay valid: both paths are taken.
  EXPECT_GT(accepted, 0);
}

}  // namespace
}  // namespace frontel
