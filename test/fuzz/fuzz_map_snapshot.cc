// The map server's snapshot reader (services/map snapshot.h). The first
// byte picks how the rest becomes a file:
//   0  the file as it is (magic, header, checksum and all);
//   1  the body, under a header the harness writes with the right length
//      and FNV-1a checksum, so the fuzzer reaches the body's parser;
//   2  a delta log (services/map delta_log.h) as it is, to DecodeDeltaLog,
//      and each delta it reads through DecodeDelta and MapStore::Apply.
// The file's bytes go to map::DecodeSnapshot, what ReadSnapshot parses.
// Properties: a bad file is refused with SnapshotError; a snapshot that
// reads back writes and reads again to the same map (version, counts, every
// block's checksum and elements, the applied deltas).

#include <filesystem>

#include "frontel/bus/map_codec.h"
#include "frontel/common/hash.h"
#include "frontel/map/delta_log.h"
#include "frontel/map_model/snapshot.h"
#include "fuzz/fuzz_support.h"

namespace frontel::fuzz {
namespace {

std::vector<uint8_t> WithHeader(const std::vector<uint8_t>& body) {
  std::vector<uint8_t> file{'F', 'R', 'N', 'T', 'L', 'M', 'A', 'P'};
  AppendPod(file, uint32_t{1});
  AppendPod(file, static_cast<uint64_t>(body.size()));
  AppendPod(file, Fnv1a64(body.data(), body.size()));
  return Concat(file, body);
}

void SameMap(const map::MapStore& a, const map::MapStore& b) {
  if (a.version() != b.version() || a.block_size_m() != b.block_size_m() || a.blocks().size() != b.blocks().size() ||
      a.applied().size() != b.applied().size()) {
    Fail("a snapshot written from a read snapshot reads back as another map");
  }
  for (auto ia = a.blocks().begin(), ib = b.blocks().begin(); ia != a.blocks().end(); ++ia, ++ib) {
    if (ia->first != ib->first || ia->second.checksum != ib->second.checksum ||
        ia->second.version != ib->second.version || ia->second.surfels != ib->second.surfels ||
        ia->second.frontels != ib->second.frontels) {
      Fail("a block changed in a snapshot round trip");
    }
  }
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  std::vector<Seed> seeds;
  map::MapStore store(0.25);
  for (int d = 0; d < 3; ++d) {
    map::MapDelta delta;
    delta.source = d == 2 ? "poi" : "tsdf";
    delta.delta_id = d + 1;
    if (d == 1) delta.clear_regions.push_back(map::ClearRegion::Sphere(Eigen::Vector3d(0.1, 0.1, 0.1), 0.05));
    for (int i = 0; i < 6; ++i) {
      map::Element e;
      e.position_W = Eigen::Vector3f(0.05f * i + 0.1f * d, 0.2f, 0.3f * (i % 2));
      e.normal_W = Eigen::Vector3f(0, 0.6f, 0.8f);
      e.radius_m = 0.005f;
      (i % 2 ? delta.frontels : delta.surfels).push_back(e);
    }
    store.Apply(delta);
    const std::string path = ScratchDir() + "/seed.fmap";
    map::WriteSnapshot(store, path);
    const std::vector<uint8_t> file = ReadFileBytes(path);
    seeds.push_back({"snapshot-" + std::to_string(d) + "-file", Concat({0}, file)});
    seeds.push_back({"snapshot-" + std::to_string(d) + "-body", Concat({1}, std::vector<uint8_t>(file.begin() + 28, file.end()))});
  }
  // A log of two deltas as frontel-map appends them.
  {
    const std::string path = ScratchDir() + "/seed.flog";
    map::DeltaLogWriter log(path, 3);
    for (int d = 0; d < 2; ++d) {
      map::MapDelta delta;
      delta.source = "tsdf";
      delta.delta_id = 10 + d;
      map::Element e;
      e.position_W = Eigen::Vector3f(0.1f * d, 0.2f, 0.3f);
      e.normal_W = Eigen::Vector3f(0, 0.6f, 0.8f);
      e.radius_m = 0.005f;
      delta.surfels.push_back(e);
      log.Append(map::EncodeDelta(delta, 0.25, map_block_t::LAYOUT_FLOAT32, 4096, 1));
    }
    log.Sync();
    seeds.push_back({"delta-log", Concat({2}, ReadFileBytes(path))});
  }
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel;
  using namespace frontel::fuzz;
  if (size < 1) return 0;
  const std::vector<uint8_t> rest(data + 1, data + size);
  if (data[0] == 2) {
    map::DeltaLogContents log;
    try {
      log = map::DecodeDeltaLog(rest);
    } catch (const map::DeltaLogError&) {
      return 0;
    }
    map::MapStore store(0.25);
    for (const auto& chunks : log.deltas) {
      try {
        store.Apply(map::DecodeDelta(chunks));
      } catch (const std::invalid_argument&) {
      }
    }
    return 0;
  }
  const std::vector<uint8_t> file = data[0] == 1 ? WithHeader(rest) : rest;
  // The bytes of the file straight into the parser ReadSnapshot runs after
  // reading it (no scratch file per input: a file write, fsync and read
  // made this target many times slower; map_persistence_test covers the files).
  std::optional<map::MapStore> store;
  try {
    store.emplace(map::DecodeSnapshot(file));
  } catch (const map::SnapshotError&) {
    return 0;
  }
  const std::vector<uint8_t> again = map::EncodeSnapshot(*store);
  SameMap(*store, map::DecodeSnapshot(again));
  return 0;
}
