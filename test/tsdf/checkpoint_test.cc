// Checkpoints of the tsdf state (checkpoint.h): the volume, Ω, the TSDF point
// cloud and Σ/Φ round-trip bit-exactly; incremental checkpoints restore what
// a full one does; torn, truncated and corrupt files are refused with the
// reason, and the state falls back to the last good one (or none).

#include "frontel/tsdf/checkpoint.h"

#include <gtest/gtest.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <tuple>

#include "tsdf_test_scenes.h"

namespace frontel::tsdf {
namespace {

namespace fs = std::filesystem;
using test::CameraAt;
using test::PlaneDepth;
using test::SmallCamera;
using test::SphereDepth;

constexpr double kE = 0.01;
constexpr int kN = 64;
const Eigen::Vector3d kHome(0, 0, 0.3);

VolumeParams Params() {
  VolumeParams p;
  p.resolution = kN;
  p.voxel_m = kE;
  p.truncation_m = 4 * kE;
  p.threads = 2;
  return p;
}

// A sphere before a wall, seen from the given eye.
void See(TsdfFusion& fusion, const Eigen::Vector3d& eye) {
  const PinholeCamera camera = SmallCamera();
  const cv::Mat sphere = SphereDepth(camera, CameraAt(eye), Eigen::Vector3d(0, 0, 0.4), 0.06);
  cv::Mat depth = PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d::UnitZ(), 0.55);
  sphere.copyTo(depth, sphere > 0);
  fusion.Integrate(depth, camera, CameraAt(eye));
}

const Poi kPoi{"p", Eigen::Vector3d(0.0, 0.0, 0.4), 0.08};

// The steps of a small task: each changes a different part of the state.
void Step(TsdfFusion& fusion, int step) {
  switch (step) {
    case 0:  // fuse: the volume
      See(fusion, {0, 0, 0});
      See(fusion, {0.04, -0.03, 0.02});
      break;
    case 1:  // POI_INIT: volume, Σ/Φ, and a revision bump
      fusion.InitPois({kPoi});
      break;
    case 2:  // OBSERVE: more frames, then Σ/Φ
      See(fusion, {-0.03, 0.02, 0.0});
      fusion.Observe();
      break;
    case 3:  // a shift: part of the volume to Ω and the point cloud
      fusion.ShiftTo(kHome + Eigen::Vector3d(0.25, -0.1, 0.05));
      break;
    case 4:  // fuse at the new place, shift back part of the way
      See(fusion, {0.25, -0.1, 0.0});
      fusion.ShiftTo(kHome + Eigen::Vector3d(0.1, 0.0, 0.0));
      fusion.Observe();
      break;
    default:  // a second POI outside the volume (eq. 6 frontels from Ω)
      fusion.InitPois({Poi{"q", Eigen::Vector3d(0.3, -0.1, 0.45), 0.05}});
      break;
  }
}
constexpr int kSteps = 6;

using Elements = std::vector<std::tuple<float, float, float, float, float, float, float>>;
Elements Sorted(const std::vector<map::Element>& elements) {
  Elements out;
  for (const map::Element& e : elements)
    out.emplace_back(e.position_W.x(), e.position_W.y(), e.position_W.z(), e.normal_W.x(), e.normal_W.y(),
                     e.normal_W.z(), e.radius_m);
  std::sort(out.begin(), out.end());
  return out;
}

// Every part of the state, compared bit for bit.
void ExpectSameState(const TsdfFusion& a, const TsdfFusion& b) {
  ASSERT_EQ(a.volume().origin_k(), b.volume().origin_k());
  int64_t mismatched = 0, known = 0;
  for (int z = 0; z < kN; ++z)
    for (int y = 0; y < kN; ++y)
      for (int x = 0; x < kN; ++x) {
        const Voxel& va = a.volume().at(x, y, z);
        const Voxel& vb = b.volume().at(x, y, z);
        mismatched += va.v != vb.v || va.w != vb.w;
        known += va.w > 0;
      }
  EXPECT_EQ(mismatched, 0) << "volume voxels differ";
  EXPECT_GT(known, 10000);
  const int nb = a.volume().blocks_per_edge();
  for (int bz = 0; bz < nb; ++bz)
    for (int by = 0; by < nb; ++by)
      for (int bx = 0; bx < nb; ++bx) {
        ASSERT_EQ(a.volume().BlockTouched(bx, by, bz), b.volume().BlockTouched(bx, by, bz))
            << bx << " " << by << " " << bz;
        ASSERT_EQ(a.volume().block_kind(bx, by, bz), b.volume().block_kind(bx, by, bz))
            << bx << " " << by << " " << bz;
      }
  // Ω voxel by voxel.
  std::vector<std::tuple<int, int, int, uint16_t>> omega_a, omega_b;
  const Eigen::Vector3i lo = Eigen::Vector3i::Constant(-(1 << 15)),
                        hi = Eigen::Vector3i::Constant((1 << 15) - 1);
  a.omega().ForEachInBox(
      lo, hi, [&](const Eigen::Vector3i& k, uint16_t w) { omega_a.emplace_back(k.x(), k.y(), k.z(), w); });
  b.omega().ForEachInBox(
      lo, hi, [&](const Eigen::Vector3i& k, uint16_t w) { omega_b.emplace_back(k.x(), k.y(), k.z(), w); });
  std::sort(omega_a.begin(), omega_a.end());
  std::sort(omega_b.begin(), omega_b.end());
  EXPECT_EQ(omega_a, omega_b) << "Ω differs";
  // The point cloud.
  std::vector<std::tuple<int, int, int, int16_t, uint16_t>> cloud_a, cloud_b;
  a.ForEachCloudVoxel(
      [&](const Eigen::Vector3i& k, const Voxel& v) { cloud_a.emplace_back(k.x(), k.y(), k.z(), v.v, v.w); });
  b.ForEachCloudVoxel(
      [&](const Eigen::Vector3i& k, const Voxel& v) { cloud_b.emplace_back(k.x(), k.y(), k.z(), v.v, v.w); });
  std::sort(cloud_a.begin(), cloud_a.end());
  std::sort(cloud_b.begin(), cloud_b.end());
  EXPECT_EQ(cloud_a, cloud_b) << "point cloud differs";
  // Σ/Φ.
  EXPECT_EQ(Sorted(a.store().Surfels()), Sorted(b.store().Surfels())) << "surfels differ";
  EXPECT_EQ(Sorted(a.store().Frontels()), Sorted(b.store().Frontels())) << "frontels differ";
  EXPECT_EQ(a.UnknownInPois({kPoi}), b.UnknownInPois({kPoi}));
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("frontel_checkpoint_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  CheckpointParams ParamsIn(const std::string& sub, double full_ratio = 100.0) const {
    CheckpointParams p;
    p.dir = (dir_ / sub).string();
    p.full_ratio = full_ratio;
    return p;
  }
  static TsdfFusion Fresh() { return TsdfFusion(Params(), kHome); }

  /// The folder `sub` holding `file` as its one checkpoint, a full one.
  CheckpointParams FolderWithFullCheckpoint(const std::string& sub, const std::vector<uint8_t>& file) const {
    const CheckpointParams params = ParamsIn(sub);
    fs::create_directories(params.dir);
    std::ofstream(params.dir + "/tsdf-1.full.ckpt", std::ios::binary)
        .write(reinterpret_cast<const char*>(file.data()), static_cast<std::streamsize>(file.size()));
    return params;
  }

  /// Load passes the file's checks and throws CheckpointError naming `reason`
  /// while applying it (`what` says which item, for the failure message).
  static void ExpectLoadThrows(const CheckpointParams& params, TsdfFusion& fusion, const std::string& reason,
                               const std::string& what) {
    try {
      TsdfCheckpointer(params).Load(fusion);
      ADD_FAILURE() << what << " was accepted";
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
  }

  fs::path dir_;
};

const std::vector<uint8_t> kServiceState = {1, 2, 3, 250, 0, 7};

TEST_F(CheckpointTest, FullRoundTripIsBitExact) {
  TsdfFusion live = Fresh();
  for (int s = 0; s < kSteps; ++s) Step(live, s);
  ASSERT_GT(live.cloud_size(), 1000u);
  ASSERT_GT(live.omega().KnownVoxels(), 10000);
  ASSERT_GT(live.store().surfel_count(), 500u);
  ASSERT_GT(live.store().frontel_count(), 100u);

  TsdfCheckpointer writer(ParamsIn("a"));
  const CheckpointWriteStats stats = writer.Write(live, kServiceState);
  EXPECT_TRUE(stats.full);
  EXPECT_GT(stats.items, 100);
  EXPECT_EQ(stats.puts, stats.items);
  EXPECT_TRUE(fs::exists(stats.path));

  TsdfFusion restored = Fresh();
  TsdfCheckpointer reader(ParamsIn("a"));
  const CheckpointLoadResult load = reader.Load(restored);
  ASSERT_TRUE(load.restored);
  EXPECT_TRUE(load.rejected.empty());
  EXPECT_EQ(load.files_applied, 1);
  EXPECT_EQ(load.service_state, kServiceState);
  ExpectSameState(live, restored);

  // The restored fusion goes on exactly as the live one does.
  See(live, {0.1, 0.0, 0.0});
  See(restored, {0.1, 0.0, 0.0});
  live.ShiftTo(kHome);
  restored.ShiftTo(kHome);
  ExpectSameState(live, restored);
}

TEST_F(CheckpointTest, IncrementalCheckpointsEqualAFullOne) {
  TsdfFusion live = Fresh();
  TsdfCheckpointer incremental(ParamsIn("incr"));
  std::vector<CheckpointWriteStats> writes;
  for (int s = 0; s < kSteps; ++s) {
    Step(live, s);
    writes.push_back(incremental.Write(live, {static_cast<uint8_t>(s)}));
  }
  // Nothing changed: an incremental checkpoint of no items.
  writes.push_back(incremental.Write(live, {99}));
  EXPECT_TRUE(writes[0].full);
  for (size_t i = 1; i < writes.size(); ++i) {
    EXPECT_FALSE(writes[i].full) << i;
    EXPECT_LT(writes[i].puts, writes[i].items) << "checkpoint " << i << " rewrote everything";
  }
  EXPECT_EQ(writes.back().puts, 0);
  EXPECT_EQ(writes.back().deletes, 0);
  EXPECT_GT(writes[4].deletes, 0) << "shifting back takes Ω leaves and cloud bricks into the volume";
  EXPECT_EQ(incremental.List().size(), writes.size());

  TsdfCheckpointer full_writer(ParamsIn("full"));
  EXPECT_TRUE(full_writer.Write(live, {99}).full);

  TsdfFusion from_incremental = Fresh(), from_full = Fresh();
  TsdfCheckpointer a(ParamsIn("incr")), b(ParamsIn("full"));
  const CheckpointLoadResult la = a.Load(from_incremental), lb = b.Load(from_full);
  ASSERT_TRUE(la.restored);
  ASSERT_TRUE(lb.restored);
  EXPECT_EQ(la.files_applied, static_cast<int>(writes.size()));
  EXPECT_EQ(la.service_state, std::vector<uint8_t>{99});
  ExpectSameState(live, from_incremental);
  ExpectSameState(from_full, from_incremental);

  // After a clean load the next checkpoint continues the chain.
  Step(from_incremental, 0);
  const CheckpointWriteStats next = a.Write(from_incremental, {100});
  EXPECT_FALSE(next.full);
  TsdfFusion again = Fresh();
  TsdfCheckpointer c(ParamsIn("incr"));
  ASSERT_TRUE(c.Load(again).restored);
  ExpectSameState(from_incremental, again);
}

TEST_F(CheckpointTest, CompactsIntoAFullCheckpoint) {
  TsdfFusion live = Fresh();
  TsdfCheckpointer writer(ParamsIn("c", /*full_ratio=*/0.1));
  Step(live, 0);
  ASSERT_TRUE(writer.Write(live, {}).full);
  bool compacted = false;
  for (int s = 1; s < kSteps; ++s) {
    Step(live, s);
    compacted |= writer.Write(live, {}).full;
  }
  EXPECT_TRUE(compacted);
  // A full checkpoint removes the files before it.
  const auto files = writer.List();
  ASSERT_FALSE(files.empty());
  EXPECT_NE(files.front().find(".full.ckpt"), std::string::npos) << files.front();
  TsdfFusion restored = Fresh();
  TsdfCheckpointer reader(ParamsIn("c"));
  ASSERT_TRUE(reader.Load(restored).restored);
  ExpectSameState(live, restored);
}

TEST_F(CheckpointTest, AStopDefersTheDueFullCheckpoint) {
  // The steps of CompactsIntoAFullCheckpoint, every Write deferring: where that test's writer compacts, this one
  // keeps adding increments.
  TsdfFusion live = Fresh();
  TsdfCheckpointer writer(ParamsIn("d", /*full_ratio=*/0.1));
  Step(live, 0);
  ASSERT_TRUE(writer.Write(live, {}, /*defer_full=*/true).full) << "no full checkpoint to build on: full all the same";
  for (int s = 1; s < kSteps; ++s) {
    Step(live, s);
    EXPECT_FALSE(writer.Write(live, kServiceState, /*defer_full=*/true).full) << "step " << s;
  }
  // The chain restores the state, and the next instance's first Write is the full one that was due.
  TsdfFusion restored = Fresh();
  TsdfCheckpointer reader(ParamsIn("d", /*full_ratio=*/0.1));
  const CheckpointLoadResult loaded = reader.Load(restored);
  ASSERT_TRUE(loaded.restored);
  EXPECT_EQ(loaded.files_applied, kSteps);
  EXPECT_EQ(loaded.service_state, kServiceState);
  ExpectSameState(live, restored);
  EXPECT_TRUE(reader.Write(restored, {}).full);
}

void FlipByte(const std::string& path, size_t from_end) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(0, std::ios::end);
  const std::streamoff at = static_cast<std::streamoff>(f.tellg()) - static_cast<std::streamoff>(from_end);
  f.seekg(at);
  char c;
  f.get(c);
  f.seekp(at);
  f.put(static_cast<char>(c ^ 0x10));
}

TEST_F(CheckpointTest, CorruptFullCheckpointIsRefusedAndTheStateStartsEmpty) {
  TsdfFusion live = Fresh();
  Step(live, 0);
  TsdfCheckpointer writer(ParamsIn("a"));
  const std::string path = writer.Write(live, kServiceState).path;
  FlipByte(path, 100);

  TsdfFusion restored = Fresh();
  TsdfCheckpointer reader(ParamsIn("a"));
  const CheckpointLoadResult load = reader.Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("body checksum mismatch"), std::string::npos) << load.rejected[0];
  EXPECT_TRUE(fs::exists(path + ".rejected"));
  EXPECT_EQ(restored.volume().CountUnknownInSphere(kPoi.center_W, kPoi.radius_m),
            Fresh().volume().CountUnknownInSphere(kPoi.center_W, kPoi.radius_m));
  EXPECT_TRUE(restored.omega().empty());
  EXPECT_EQ(restored.store().surfel_count(), 0u);

  // The next checkpoint is a full one again and loads.
  const CheckpointWriteStats next = reader.Write(live, kServiceState);
  EXPECT_TRUE(next.full);
  TsdfFusion again = Fresh();
  ASSERT_TRUE(TsdfCheckpointer(ParamsIn("a")).Load(again).restored);
  ExpectSameState(live, again);
}

TEST_F(CheckpointTest, TruncatedAndForeignFilesAreRefused) {
  TsdfFusion live = Fresh();
  Step(live, 0);
  TsdfCheckpointer writer(ParamsIn("a"));
  const std::string path = writer.Write(live, {}).path;
  const auto size = fs::file_size(path);
  fs::resize_file(path, size / 2);
  TsdfFusion restored = Fresh();
  CheckpointLoadResult load = TsdfCheckpointer(ParamsIn("a")).Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("truncated"), std::string::npos) << load.rejected[0];

  // A file of another format under a checkpoint's name.
  const std::string foreign = (dir_ / "a" / "tsdf-000000000009.full.ckpt").string();
  std::ofstream(foreign) << "not a checkpoint at all, but long enough to have a header of 64 bytes........";
  load = TsdfCheckpointer(ParamsIn("a")).Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("not a frontel-tsdf checkpoint"), std::string::npos) << load.rejected[0];
}

TEST_F(CheckpointTest, AKillMidWriteLeavesThePreviousCheckpoint) {
  TsdfFusion live = Fresh();
  Step(live, 0);
  TsdfCheckpointer writer(ParamsIn("a"));
  const std::string path = writer.Write(live, {}).path;
  // What a kill during the next write leaves: a half-written temporary file.
  const std::string torn = (dir_ / "a" / "tsdf-000000000002.incr.ckpt.tmp").string();
  {
    std::ifstream in(path, std::ios::binary);
    std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(torn, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 3));
  }
  TsdfFusion restored = Fresh();
  const CheckpointLoadResult load = TsdfCheckpointer(ParamsIn("a")).Load(restored);
  ASSERT_TRUE(load.restored);
  EXPECT_TRUE(load.rejected.empty());
  ExpectSameState(live, restored);
}

TEST_F(CheckpointTest, CorruptIncrementRestoresTheStateBeforeIt) {
  TsdfFusion live = Fresh();
  TsdfCheckpointer writer(ParamsIn("a"));
  std::vector<std::string> paths;
  for (int s = 0; s < 3; ++s) {
    Step(live, s);
    paths.push_back(writer.Write(live, {static_cast<uint8_t>(s)}).path);
  }
  TsdfFusion at_second = Fresh();
  {
    // What the folder held after the second checkpoint.
    Step(at_second, 0);
    Step(at_second, 1);
  }
  Step(live, 3);
  paths.push_back(writer.Write(live, {3}).path);
  FlipByte(paths[2], 10);  // the third checkpoint: the fourth follows it

  TsdfFusion restored = Fresh();
  TsdfCheckpointer reader(ParamsIn("a"));
  const CheckpointLoadResult load = reader.Load(restored);
  ASSERT_TRUE(load.restored);
  EXPECT_EQ(load.files_applied, 2);
  EXPECT_EQ(load.service_state, std::vector<uint8_t>{1});
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find(paths[2]), std::string::npos) << load.rejected[0];
  ExpectSameState(at_second, restored);
  // The next checkpoint is full, so the refused link stops mattering.
  EXPECT_TRUE(reader.Write(restored, {}).full);
}

TEST_F(CheckpointTest, OtherVolumeParamsAreRefused) {
  TsdfFusion live = Fresh();
  Step(live, 0);
  TsdfCheckpointer(ParamsIn("a")).Write(live, {});
  VolumeParams other = Params();
  other.truncation_m = 3 * kE;
  TsdfFusion restored(other, kHome);
  const CheckpointLoadResult load = TsdfCheckpointer(ParamsIn("a")).Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("the config has"), std::string::npos) << load.rejected[0];
}

// A full checkpoint whose body the test writes itself (the layout of
// checkpoint.h), with correct sizes and hashes: one point cloud brick at
// brick index `brick_x`. Format 1 (before Σ/Φ moved into map blocks) had no
// element block edge in its body.
// A full checkpoint holding one put item (kind, key, payload), written by hand.
std::vector<uint8_t> FullCheckpointWithItem(const TsdfFusion& fusion, uint8_t kind, const std::array<int32_t, 4>& key,
                                            const std::vector<uint8_t>& payload, uint32_t format = 2,
                                            std::optional<Eigen::Vector3i> origin = std::nullopt) {
  std::vector<uint8_t> raw;
  auto put = [&](auto v) {
    const size_t at = raw.size();
    raw.resize(at + sizeof(v));
    std::memcpy(raw.data() + at, &v, sizeof(v));
  };
  const VolumeParams p = Params();
  put(static_cast<uint32_t>(p.resolution));
  put(p.voxel_m);
  put(p.truncation_m);
  put(static_cast<int32_t>(p.max_weight));
  if (format >= 2) put(fusion.store().block_size_m());
  for (int i = 0; i < 3; ++i) put(static_cast<int32_t>(origin.value_or(fusion.volume().origin_k())[i]));
  put(uint64_t{0});  // service state
  put(uint64_t{0});  // deletes
  put(uint64_t{1});  // puts
  put(kind);
  for (int32_t k : key) put(k);
  put(static_cast<uint32_t>(payload.size()));
  raw.insert(raw.end(), payload.begin(), payload.end());
  std::vector<uint8_t> body(ZSTD_compressBound(raw.size()));
  body.resize(ZSTD_compress(body.data(), body.size(), raw.data(), raw.size(), 1));
  std::vector<uint8_t> file;
  auto put_file = [&](auto v) {
    const size_t at = file.size();
    file.resize(at + sizeof(v));
    std::memcpy(file.data() + at, &v, sizeof(v));
  };
  for (char c : std::string("FRNTLTSD")) file.push_back(static_cast<uint8_t>(c));
  put_file(format);
  put_file(uint32_t{1});  // full
  put_file(uint64_t{1});  // seq
  put_file(uint64_t{1});  // base seq
  put_file(static_cast<uint64_t>(raw.size()));
  put_file(static_cast<uint64_t>(body.size()));
  put_file(CheckpointHash(body.data(), body.size(), 2));
  put_file(CheckpointHash(file.data(), file.size(), 1));
  file.insert(file.end(), body.begin(), body.end());
  return file;
}

// One cloud brick (kind 3) at (brick_x, 0, 0) holding voxel 0 (v 100, w 3).
std::vector<uint8_t> FullCheckpointWithCloudBrick(const TsdfFusion& fusion, int32_t brick_x, uint32_t format = 2) {
  const std::vector<uint8_t> voxel{0, 0, 100, 0, 3, 0};  // u16 index 0, i16 v 100, u16 w 3 (little-endian)
  return FullCheckpointWithItem(fusion, 3, {brick_x, 0, 0, 0}, voxel, format);
}

// Format 2 holds Σ/Φ by map block of the fusion's element map; a format 1
// file is refused naming both formats, and so is one of another block edge.
TEST_F(CheckpointTest, AFormat1FileOrAnotherElementBlockEdgeIsRefusedByName) {
  TsdfFusion restored = Fresh();
  const CheckpointParams params =
      FolderWithFullCheckpoint("f1", FullCheckpointWithCloudBrick(restored, 5, 1));
  CheckpointLoadResult load = TsdfCheckpointer(params).Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("format 1, this build reads format 2"), std::string::npos)
      << load.rejected[0];

  // Written with blocks of 0.5 m, read by a fusion holding Σ/Φ in blocks of 0.25 m.
  const CheckpointParams other = ParamsIn("edge");
  TsdfFusion coarse(Params(), kHome, 0.5);
  Step(coarse, 0);
  TsdfCheckpointer(other).Write(coarse, {});
  load = TsdfCheckpointer(other).Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("blocks of 0.500000 m; this tsdf holds them in blocks of 0.250000 m"),
            std::string::npos)
      << load.rejected[0];
}

// Found by fuzz_tsdf_checkpoint: a full checkpoint's cloud brick key was
// multiplied by 8 unchecked (signed overflow for |k| >= 2^28, voxels at
// wrapped places); only incremental ones were range-checked.
TEST_F(CheckpointTest, CloudBricksOutsideOmegaAreRefused) {
  for (const auto& [brick_x, ok] : {std::pair{5, true}, std::pair{1 << 28, false}, std::pair{1 << 12, false},
                                    std::pair{-(1 << 12), true}}) {
    SCOPED_TRACE(brick_x);
    TsdfFusion restored = Fresh();
    const CheckpointParams params =
        FolderWithFullCheckpoint(std::to_string(brick_x), FullCheckpointWithCloudBrick(restored, brick_x));
    if (ok) {
      const CheckpointLoadResult load = TsdfCheckpointer(params).Load(restored);
      EXPECT_TRUE(load.restored);
      EXPECT_EQ(restored.cloud_size(), 1u);
    } else {
      ExpectLoadThrows(params, restored, "point cloud brick out of range",
                       "a cloud brick at " + std::to_string(brick_x));
    }
  }
}

// Found by fuzz_tsdf_checkpoint (UBSan): an Ω leaf origin near INT_MAX
// overflowed origin + edge in the range check (wrapping, it passed).
TEST_F(CheckpointTest, OmegaLeavesNearTheIntegerLimitsAreRefused) {
  const std::vector<uint8_t> weight{5, 0};  // one u16 weight for the whole leaf
  for (const int32_t x : {std::numeric_limits<int32_t>::max() - 7, std::numeric_limits<int32_t>::min()}) {
    SCOPED_TRACE(x);
    TsdfFusion restored = Fresh();
    const CheckpointParams params = FolderWithFullCheckpoint(
        "leaf" + std::to_string(x), FullCheckpointWithItem(restored, 2, {x, 0, 0, 8}, weight));
    ExpectLoadThrows(params, restored, "leaf with a bad origin or edge",
                     "an Ω leaf at x = " + std::to_string(x));
  }
}

// A block-aligned volume origin near INT_MAX: origin + resolution wrapped
// past the range check before (UBSan's finding in fuzz_tsdf_checkpoint).
TEST_F(CheckpointTest, AVolumeOriginNearTheIntegerLimitIsRefused) {
  const int32_t x = std::numeric_limits<int32_t>::max() - 7;  // a multiple of the block edge
  TsdfFusion restored = Fresh();
  const CheckpointParams params = FolderWithFullCheckpoint(
      "origin", FullCheckpointWithItem(restored, 2, {0, 0, 0, 8}, {5, 0}, 2, Eigen::Vector3i(x, 0, 0)));
  const CheckpointLoadResult load = TsdfCheckpointer(params).Load(restored);
  EXPECT_FALSE(load.restored);
  ASSERT_EQ(load.rejected.size(), 1u);
  EXPECT_NE(load.rejected[0].find("volume origin out of range"), std::string::npos) << load.rejected[0];
}

// A volume block key near the integer limits: key - origin overflowed int
// (UBSan's finding in fuzz_tsdf_checkpoint; without the sanitizer the wrap
// happened to refuse it too, so this case fails only in a sanitize build).
TEST_F(CheckpointTest, VolumeBlockKeysNearTheIntegerLimitsAreRefused) {
  const std::vector<uint8_t> block(TsdfVolume::kBlockVoxels * sizeof(Voxel), 0);
  for (const int32_t x : {std::numeric_limits<int32_t>::max(), std::numeric_limits<int32_t>::min()}) {
    SCOPED_TRACE(x);
    TsdfFusion restored = Fresh();
    const CheckpointParams params = FolderWithFullCheckpoint(
        "block" + std::to_string(x), FullCheckpointWithItem(restored, 1, {x, 0, 0, 0}, block));
    ExpectLoadThrows(params, restored, "volume block outside the volume",
                     "a volume block at x = " + std::to_string(x));
  }
}

TEST_F(CheckpointTest, BadParamsAreRefused) {
  CheckpointParams p = ParamsIn("a");
  p.period_s = 0;
  EXPECT_THROW(TsdfCheckpointer{p}, std::invalid_argument);
  p = ParamsIn("a");
  p.dir = "";
  EXPECT_THROW(TsdfCheckpointer{p}, std::invalid_argument);
  // A file where the folder should be.
  fs::create_directories(dir_);
  std::ofstream((dir_ / "file").string()) << "x";
  p = ParamsIn("file");
  try {
    TsdfCheckpointer checkpointer(p);
    FAIL() << "a file as the folder was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint.dir"), std::string::npos) << e.what();
  }
}

TEST(CheckpointHash, IsStableAndSpreads) {
  const std::vector<uint8_t> zeros(2048, 0);
  std::vector<uint8_t> one = zeros;
  one[2047] = 1;
  EXPECT_NE(CheckpointHash(zeros.data(), zeros.size()), CheckpointHash(one.data(), one.size()));
  EXPECT_NE(CheckpointHash(zeros.data(), 2047), CheckpointHash(zeros.data(), 2048));
  // The same high bit in two words (a pattern a plain multiply-xor misses).
  std::vector<uint8_t> two = zeros;
  two[7] = 0x80;
  two[15] = 0x80;
  EXPECT_NE(CheckpointHash(zeros.data(), zeros.size()), CheckpointHash(two.data(), two.size()));
  // Known answer: the format depends on it staying put.
  EXPECT_EQ(CheckpointHash("frontel", 7), 942398398613847707ull);
  EXPECT_EQ(CheckpointHash(zeros.data(), zeros.size()), 2545848655889420230ull);
}

}  // namespace
}  // namespace frontel::tsdf
