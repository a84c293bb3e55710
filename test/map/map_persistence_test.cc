// Snapshots (restart, corrupt and truncated files) and the PLY export, in
// the library and through the frontel-map command line.

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>

#include "frontel/bus/map_codec.h"
#include "frontel/common/hash.h"
#include "frontel/map/delta_log.h"
#include "frontel/map/map_service.h"
#include "frontel/map_model/ply.h"
#include "frontel/map_model/snapshot.h"
#include "map_test_util.h"
#include "support/test_support.h"

namespace frontel::map {
namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    path_ = (fs::temp_directory_path() / ("frontel-map-test-" + std::to_string(::getpid()) + "-" +
                                          std::to_string(counter_++)))
                .string();
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const std::string& path() const { return path_; }

 private:
  static inline int counter_ = 0;
  std::string path_;
};

MapParams Params(const std::string& dir) {
  MapParams p;
  p.snapshot_dir = dir;
  p.keep_snapshots = 3;
  return p;
}

void Feed(MapService& service, const MapDelta& delta) {
  for (const auto& chunk : EncodeDelta(delta, 0.25, map_block_t::LAYOUT_FLOAT32, 64 * 1024, 1)) {
    ASSERT_NE(service.OnDeltaChunk(chunk, 0), MapService::DeltaResult::kRejected);
  }
}

void ExpectSameStore(const MapStore& a, const MapStore& b) {
  EXPECT_EQ(a.version(), b.version());
  ASSERT_EQ(a.blocks().size(), b.blocks().size());
  for (const auto& [key, block] : a.blocks()) {
    const Block* other = b.Find(key);
    ASSERT_NE(other, nullptr);
    EXPECT_EQ(other->version, block.version);
    EXPECT_EQ(other->checksum, block.checksum);
    EXPECT_EQ(other->surfels, block.surfels);
    EXPECT_EQ(other->frontels, block.frontels);
  }
}

TEST(MapSnapshot, RestartedServiceReloadsItsSnapshot) {
  TempDir dir;
  std::mt19937 random(21);
  std::unique_ptr<MapStore> before;
  {
    MapService service(Params(dir.path()));
    EXPECT_EQ(service.loaded_snapshot(), "");
    for (int i = 1; i <= 3; ++i) {
      Feed(service, test::RandomDelta(random, "tsdf", i, 2000, -1, 1));
      ASSERT_TRUE(service.SaveSnapshotIfDirty());
    }
    EXPECT_EQ(service.counters().snapshots_written, 3);
    before = std::make_unique<MapStore>(service.store());
  }
  MapService restarted(Params(dir.path()));
  EXPECT_NE(restarted.loaded_snapshot(), "");
  ExpectSameStore(*before, restarted.store());
  // The applied delta ids survive the restart: a re-sent delta changes nothing.
  std::mt19937 again(21);
  Feed(restarted, test::RandomDelta(again, "tsdf", 1, 2000, -1, 1));
  EXPECT_EQ(restarted.store().version(), 3);
  EXPECT_EQ(restarted.counters().deltas_duplicate, 1);
  // No temporary files are left behind: snapshots and delta logs only.
  for (const auto& entry : fs::directory_iterator(dir.path())) {
    EXPECT_TRUE(entry.path().extension() == ".fmap" || entry.path().extension() == ".flog") << entry.path();
  }
}

TEST(MapSnapshot, CorruptOrTruncatedNewestFallsBackToPreviousGood) {
  TempDir dir;
  std::mt19937 random(22);
  std::unique_ptr<MapStore> at_version_2;
  {
    MapService service(Params(dir.path()));
    for (int i = 1; i <= 3; ++i) {
      Feed(service, test::RandomDelta(random, "tsdf", i, 1000, -1, 1));
      ASSERT_TRUE(service.SaveSnapshotIfDirty());
      if (i == 2) at_version_2 = std::make_unique<MapStore>(service.store());
    }
  }
  // The snapshots alone (the delta logs would bring a fallback up to date:
  // DeltaLog tests below).
  for (const auto& [version, path] : ListDeltaLogs(dir.path())) fs::remove(path);
  SnapshotDirectory snapshots(dir.path(), 3);
  const auto files = snapshots.List();
  ASSERT_EQ(files.size(), 3u);

  // One flipped byte in the middle of the newest.
  {
    std::fstream f(files[0], std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(files[0]) / 2));
    f.put('\x5a');
  }
  EXPECT_THROW(ReadSnapshot(files[0]), SnapshotError);
  {
    MapService service(Params(dir.path()));
    EXPECT_EQ(service.loaded_snapshot(), files[1]);
    ASSERT_EQ(service.rejected_snapshots().size(), 1u);
    EXPECT_NE(service.rejected_snapshots()[0].find("checksum"), std::string::npos) << service.rejected_snapshots()[0];
    EXPECT_EQ(service.counters().snapshots_rejected, 1);
    ExpectSameStore(*at_version_2, service.store());
  }

  // Truncated (a write cut short): detected as well, next older one used.
  fs::resize_file(files[1], fs::file_size(files[1]) - 100);
  try {
    ReadSnapshot(files[1]);
    ADD_FAILURE() << "truncated snapshot read without error";
  } catch (const SnapshotError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  MapService service(Params(dir.path()));
  EXPECT_EQ(service.loaded_snapshot(), files[2]);
  EXPECT_EQ(service.store().version(), 1);
  EXPECT_EQ(service.rejected_snapshots().size(), 2u);

  // Not a snapshot at all, and an empty file.
  std::ofstream(dir.path() + "/snapshot-000000000009.fmap") << "hello";
  std::ofstream(dir.path() + "/snapshot-000000000010.fmap");
  MapService again(Params(dir.path()));
  EXPECT_EQ(again.store().version(), 1);
  EXPECT_EQ(again.rejected_snapshots().size(), 4u);
}

// --- the delta log ------------------------------------------------------

MapParams LogParams(const std::string& dir, double ratio) {
  MapParams p = Params(dir);
  p.snapshot_log_ratio = ratio;
  return p;
}

// Deltas 1..n (random, `elements` each) into a server on `dir`, each made
// durable as the node does before MAP_STATUS (Persist); then the server goes
// as a kill would take it (no clean stop). after(i, service) runs after
// delta i. Returns the map it held.
MapStore RunUntilKilled(const std::string& dir, double ratio, uint32_t seed, int n, int elements,
                        const std::function<void(int, MapService&)>& after = {}) {
  std::mt19937 random(seed);
  MapService service(LogParams(dir, ratio));
  for (int i = 1; i <= n; ++i) {
    Feed(service, test::RandomDelta(random, "tsdf", i, elements, -1, 1));
    EXPECT_TRUE(service.Persist());
    if (after) after(i, service);
  }
  return service.store();
}

// The deltas of a killed server (no clean stop, no SaveSnapshotIfDirty):
// the first one in a full snapshot, the rest in the log, replayed on start.
TEST(DeltaLog, AKilledServersLoggedDeltasAreReplayed) {
  TempDir dir;
  const MapStore before = RunUntilKilled(dir.path(), 1000.0, 31, 5, 800, [](int i, MapService& service) {
    if (i < 5) return;
    EXPECT_EQ(service.counters().snapshots_written, 1) << "only the first: the log is far under 1000x it";
    EXPECT_EQ(service.counters().log_syncs, 4);
  });
  EXPECT_EQ(SnapshotDirectory(dir.path(), 3).List().size(), 1u);
  MapService restarted(LogParams(dir.path(), 1000.0));
  EXPECT_NE(restarted.loaded_snapshot().find("snapshot-000000000001.fmap"), std::string::npos)
      << restarted.loaded_snapshot();
  EXPECT_EQ(restarted.counters().deltas_replayed, 4);
  EXPECT_EQ(restarted.counters().log_problems, 0);
  ExpectSameStore(before, restarted.store());
  // What the log brought is a snapshot of its own now, with a new log behind it.
  EXPECT_EQ(restarted.counters().snapshots_written, 1);
  const auto logs = ListDeltaLogs(dir.path());
  ASSERT_FALSE(logs.empty());
  EXPECT_EQ(logs.back().first, 5);
  // The ids came back too: a re-sent delta changes nothing.
  std::mt19937 again(31);
  for (int i = 1; i <= 3; ++i) {
    const MapDelta d = test::RandomDelta(again, "tsdf", i, 800, -1, 1);
    if (i == 3) Feed(restarted, d);
  }
  EXPECT_EQ(restarted.store().version(), 5);
  EXPECT_EQ(restarted.counters().deltas_duplicate, 1);
}

// A record cut short (a crash while appending) or damaged ends the replay
// there: the deltas before it are kept, and the start-up names the problem.
TEST(DeltaLog, ATornOrDamagedRecordEndsTheReplayThere) {
  for (const bool torn : {true, false}) {
    SCOPED_TRACE(torn ? "torn" : "damaged");
    TempDir dir;
    std::unique_ptr<MapStore> at_version_4;
    RunUntilKilled(dir.path(), 1000.0, 32, 5, 500, [&](int i, MapService& service) {
      if (i == 4) at_version_4 = std::make_unique<MapStore>(service.store());
    });
    const auto logs = ListDeltaLogs(dir.path());
    ASSERT_EQ(logs.size(), 1u);
    const std::string log = logs[0].second;
    const DeltaLogContents whole = ReadDeltaLog(log);
    EXPECT_EQ(whole.base_version, 1);
    ASSERT_EQ(whole.deltas.size(), 4u);
    EXPECT_EQ(whole.stopped, "");
    if (torn) {
      fs::resize_file(log, fs::file_size(log) - 7);
    } else {
      std::fstream f(log, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(static_cast<std::streamoff>(fs::file_size(log) - 100));
      f.put('\x5a');
    }
    const DeltaLogContents cut = ReadDeltaLog(log);
    EXPECT_EQ(cut.deltas.size(), 3u);
    EXPECT_NE(cut.stopped.find(torn ? "record 3: cut short" : "record 3: checksum mismatch"), std::string::npos)
        << cut.stopped;
    MapService restarted(LogParams(dir.path(), 1000.0));
    EXPECT_EQ(restarted.counters().deltas_replayed, 3);
    EXPECT_EQ(restarted.counters().log_problems, 1);
    EXPECT_NE(restarted.counters().last_error.find(log), std::string::npos) << restarted.counters().last_error;
    ExpectSameStore(*at_version_4, restarted.store());
  }
  // Not a log at all.
  TempDir dir;
  std::ofstream(dir.path() + "/deltas-000000000000.flog") << "hello";
  EXPECT_THROW(ReadDeltaLog(dir.path() + "/deltas-000000000000.flog"), DeltaLogError);
  MapService service(LogParams(dir.path(), 1.0));
  EXPECT_EQ(service.counters().log_problems, 1);
  EXPECT_EQ(service.store().version(), 0);
}

// Damaged records under a right checksum (so the chunks' parser sees them):
// each is refused with its reason or reads as chunks that decode or are
// refused by DecodeDelta; nothing else escapes, nothing allocates by a
// claimed count.
TEST(DeltaLog, RandomDamageUnderARightChecksumIsRefusedWithAReason) {
  TempDir dir;
  RunUntilKilled(dir.path(), 1000.0, 35, 3, 50);
  const auto logs = ListDeltaLogs(dir.path());
  ASSERT_EQ(logs.size(), 1u);
  std::ifstream in(logs[0].second, std::ios::binary);
  const std::vector<uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(DecodeDeltaLog(file).deltas.size(), 2u);
  constexpr size_t kHeader = 20, kRecordHeader = 16;
  uint64_t first_payload = 0;
  std::memcpy(&first_payload, file.data() + kHeader, 8);
  std::mt19937 random(36);
  int refused = 0, read = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<uint8_t> damaged(file.begin(), file.begin() + static_cast<std::ptrdiff_t>(kHeader + kRecordHeader + first_payload));
    const size_t at = kHeader + kRecordHeader + random() % first_payload;
    for (int k = 0; k < 1 + static_cast<int>(random() % 4); ++k) {
      damaged[std::min(damaged.size() - 1, at + random() % 8)] = static_cast<uint8_t>(random());
    }
    const uint64_t checksum = Fnv1a64(damaged.data() + kHeader + kRecordHeader, first_payload);
    std::memcpy(damaged.data() + kHeader + 8, &checksum, 8);
    const DeltaLogContents log = DecodeDeltaLog(damaged);  // throws only for a bad header
    if (!log.stopped.empty()) {
      ++refused;
      EXPECT_EQ(log.stopped.rfind("record 0: ", 0), 0u) << log.stopped;
      continue;
    }
    ++read;
    MapStore store(0.25);
    try {
      store.Apply(DecodeDelta(log.deltas.at(0)));
    } catch (const std::invalid_argument&) {
    }
  }
  EXPECT_GT(refused, 0);
  std::printf("2000 damaged records: %d refused by the log's parser, %d read as chunks\n", refused, read);
}

// A corrupt newest snapshot: the older one and the logs after it, in order,
// give the same map.
TEST(DeltaLog, AFallbackSnapshotIsBroughtUpToDateByTheLogsAfterIt) {
  TempDir dir;
  const MapStore before = RunUntilKilled(dir.path(), 1000.0, 33, 5, 500, [](int i, MapService& service) {
    if (i == 3) {
      EXPECT_TRUE(service.SaveSnapshotIfDirty());  // snapshot 3, a log from 3 on
    }
  });
  const auto files = SnapshotDirectory(dir.path(), 3).List();
  ASSERT_EQ(files.size(), 2u);
  ASSERT_EQ(ListDeltaLogs(dir.path()).size(), 2u);
  {
    std::fstream f(files[0], std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(files[0]) / 2));
    f.put('\x5a');
  }
  MapService restarted(LogParams(dir.path(), 1000.0));
  EXPECT_EQ(restarted.loaded_snapshot(), files[1]);
  EXPECT_EQ(restarted.counters().snapshots_rejected, 1);
  EXPECT_EQ(restarted.counters().deltas_replayed, 4);
  ExpectSameStore(before, restarted.store());
}

// The ratio decides how often the whole map is written: 0 is a full
// snapshot per batch (no log), a large one a single snapshot; in between,
// some of each, and a restart gives the same map whichever it was.
TEST(DeltaLog, TheRatioSetsHowOftenTheWholeMapIsWritten) {
  for (const double ratio : {0.0, 1.0, 1000.0}) {
    SCOPED_TRACE(ratio);
    TempDir dir;
    int64_t snapshots = 0, syncs = 0;
    const MapStore before = RunUntilKilled(dir.path(), ratio, 34, 20, 200, [&](int, MapService& service) {
      snapshots = service.counters().snapshots_written;
      syncs = service.counters().log_syncs;
    });
    EXPECT_EQ(snapshots + syncs, 20);
    if (ratio == 0.0) {
      EXPECT_EQ(snapshots, 20);
    }
    if (ratio == 1.0) {
      EXPECT_GT(snapshots, 1);
      EXPECT_GT(syncs, snapshots) << "the map grows: each snapshot is bigger than the last";
    }
    if (ratio == 1000.0) {
      EXPECT_EQ(snapshots, 1);
    }
    EXPECT_LE(SnapshotDirectory(dir.path(), 3).List().size(), 3u);
    MapService restarted(LogParams(dir.path(), ratio));
    ExpectSameStore(before, restarted.store());
  }
}

// What WriteSnapshot puts in the file is EncodeSnapshot's bytes, and
// DecodeSnapshot (ReadSnapshot's parser, the fuzz target's entry) reads them.
TEST(MapSnapshot, TheFileIsTheEncodedSnapshotAndDecodesBack) {
  TempDir dir;
  std::mt19937 random(5);
  MapStore store(0.25);
  store.Apply(test::RandomDelta(random, "tsdf", 1, 500, -1, 1));
  store.Apply(test::RandomDelta(random, "poi", 2, 100, -0.5, 0.5));
  const std::string path = dir.path() + "/s.fmap";
  WriteSnapshot(store, path);
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::vector<uint8_t> encoded = EncodeSnapshot(store);
  EXPECT_EQ(file, encoded);
  ASSERT_GE(encoded.size(), 28u);
  uint64_t body_bytes = 0;
  std::memcpy(&body_bytes, encoded.data() + 12, 8);
  EXPECT_EQ(body_bytes, encoded.size() - 28) << "the header's length is the body's";
  ExpectSameStore(DecodeSnapshot(encoded), store);
  ExpectSameStore(ReadSnapshot(path), store);
  std::vector<uint8_t> cut(encoded.begin(), encoded.end() - 1);
  EXPECT_THROW(DecodeSnapshot(cut), SnapshotError);
}

TEST(MapSnapshot, KeepsOnlyTheNewestFew) {
  TempDir dir;
  std::mt19937 random(23);
  MapParams p = Params(dir.path());
  p.keep_snapshots = 2;
  MapService service(p);
  for (int i = 1; i <= 5; ++i) {
    Feed(service, test::RandomDelta(random, "tsdf", i, 10, -1, 1));
    service.SaveSnapshotIfDirty();
  }
  const auto files = SnapshotDirectory(dir.path(), 2).List();
  ASSERT_EQ(files.size(), 2u);
  EXPECT_NE(files[0].find("000000000005"), std::string::npos);
}

TEST(MapPly, ExportReadsBack) {
  TempDir dir;
  std::mt19937 random(24);
  MapStore store(0.25);
  store.Apply(test::RandomDelta(random, "tsdf", 1, 3000, -1, 1));
  const std::string path = dir.path() + "/map.ply";
  WritePly(store, path);
  const auto back = ReadPly(path);
  size_t i = 0, frontels = 0;
  for (const auto& [key, block] : store.blocks()) {
    for (const auto* part : {&block.surfels, &block.frontels}) {
      for (const Element& e : *part) {
        ASSERT_LT(i, back.size());
        EXPECT_EQ(back[i].element, e);
        EXPECT_EQ(back[i].frontel, part == &block.frontels);
        frontels += back[i].frontel ? 1 : 0;
        ++i;
      }
    }
  }
  EXPECT_EQ(i, back.size());
  EXPECT_EQ(static_cast<int64_t>(frontels), store.Counts().frontels);
  std::ifstream header(path);
  std::string text((std::istreambuf_iterator<char>(header)), {});
  for (const char* field : {"property float x", "property float normal_x", "property float radius", "property uchar frontel"}) {
    EXPECT_NE(text.find(field), std::string::npos) << field;
  }
}

TEST(MapCommandLine, InspectAndExport) {
  TempDir dir;
  std::mt19937 random(25);
  {
    MapService service(Params(dir.path()));
    Feed(service, test::RandomDelta(random, "tsdf", 1, 400, -1, 1));
    service.SaveSnapshotIfDirty();
  }
  const std::string binary = frontel::test::BinaryDir() + "/bin/frontel-map";
  const std::string snapshot = SnapshotDirectory(dir.path(), 3).List().at(0);
  {
    frontel::test::ChildProcess inspect({binary, "inspect", snapshot});
    EXPECT_EQ(inspect.Wait(30), 0);
  }
  const std::string ply = dir.path() + "/out.ply";
  {
    frontel::test::ChildProcess exporter({binary, "export", "--ply", ply, "--snapshot-dir", dir.path(), "--config",
                                          frontel::test::SourceDir() + "/config/system.yaml"});
    ASSERT_EQ(exporter.Wait(30), 0);
  }
  EXPECT_EQ(ReadPly(ply).size(), 400u);
  // A killed server's folder: the export holds the logged deltas too.
  {
    TempDir killed;
    const MapCounts held = RunUntilKilled(killed.path(), 1000.0, 26, 3, 300).Counts();
    ASSERT_FALSE(ListDeltaLogs(killed.path()).empty());
    frontel::test::ChildProcess exporter({binary, "export", "--ply", ply, "--snapshot-dir", killed.path(),
                                          "--config", frontel::test::SourceDir() + "/config/system.yaml"});
    ASSERT_EQ(exporter.Wait(30), 0);
    EXPECT_EQ(static_cast<int64_t>(ReadPly(ply).size()), held.surfels + held.frontels);
  }
  std::ofstream(dir.path() + "/broken.fmap") << "FRNTLMAP but not really";
  frontel::test::ChildProcess bad({binary, "inspect", dir.path() + "/broken.fmap"});
  EXPECT_EQ(bad.Wait(30), 1);
}

}  // namespace
}  // namespace frontel::map
