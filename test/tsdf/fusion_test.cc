// KinFu LS shifting with the TSDF point cloud and Ω, POI initialisation
// (eq. 6) and Σ/Φ bookkeeping across shifts.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <random>
#include <set>
#include <unordered_set>

#include "frontel/map_model/change_tracker.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/map_delta.h"
#include "tsdf_test_scenes.h"

namespace frontel::tsdf {
namespace {

using test::CameraAt;
using test::PlaneDepth;
using test::SmallCamera;
using test::SphereDepth;

constexpr double kE = 0.01;
constexpr int kN = 64;
constexpr double kEdge = kN * kE;

VolumeParams Params() {
  VolumeParams p;
  p.resolution = kN;
  p.voxel_m = kE;
  p.truncation_m = 4 * kE;
  p.threads = 2;
  return p;
}

struct Key {
  size_t operator()(const Eigen::Vector3i& k) const {
    return (static_cast<size_t>(k.x() + 4096) * 8192 + (k.y() + 4096)) * 8192 + (k.z() + 4096);
  }
};

// A sphere before a wall seen from two poses; the volume centred at (0, 0, 0.3).
TsdfFusion FusedSphere() {
  TsdfFusion fusion(Params(), Eigen::Vector3d(0, 0, 0.3));
  const PinholeCamera camera = SmallCamera();
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0, 0, 0.0), Eigen::Vector3d(0.04, -0.03, 0.02)}) {
    // A small sphere in front of a wall: both surfaces and much empty space.
    const cv::Mat sphere = SphereDepth(camera, CameraAt(eye), Eigen::Vector3d(0, 0, 0.4), 0.06);
    cv::Mat depth = PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d::UnitZ(), 0.55);
    sphere.copyTo(depth, sphere > 0);
    fusion.Integrate(depth, camera, CameraAt(eye));
  }
  EXPECT_EQ(fusion.stats().shifts, 0);
  return fusion;
}

void ExpectSameVoxels(const TsdfVolume& a, const TsdfFusion& b) {
  int64_t known = 0;
  for (int z = 0; z < kN; ++z)
    for (int y = 0; y < kN; ++y)
      for (int x = 0; x < kN; ++x) {
        const Voxel va = a.at(x, y, z);
        const Voxel vb = b.Lookup(a.origin_k() + Eigen::Vector3i(x, y, z));
        ASSERT_EQ(va.w, vb.w) << x << " " << y << " " << z;
        if (va.w) {
          ASSERT_EQ(va.v, vb.v) << x << " " << y << " " << z;
          ++known;
        }
      }
  EXPECT_GT(known, 10000);
}

TEST(TsdfFusion, ShiftAwayAndBackRestoresTheTsdf) {
  TsdfFusion fusion = FusedSphere();
  const TsdfVolume before = fusion.volume();
  const Eigen::Vector3d home = before.Center_W();
  // Partly overlapping, then disjoint, then home.
  fusion.ShiftTo(home + Eigen::Vector3d(0.25, -0.1, 0.05));
  ExpectSameVoxels(before, fusion);  // through the volume, the cloud and Ω
  fusion.ShiftTo(home + Eigen::Vector3d(2.0, 0.0, 0.0));
  EXPECT_GT(fusion.cloud_size(), 1000u);
  EXPECT_GT(fusion.omega().KnownVoxels(), 10000);
  ExpectSameVoxels(before, fusion);
  fusion.ShiftTo(home);
  EXPECT_EQ(fusion.volume().origin_k(), before.origin_k());
  // Stored losslessly: "within quantisation" holds with equality.
  for (int z = 0; z < kN; ++z)
    for (int y = 0; y < kN; ++y)
      for (int x = 0; x < kN; ++x) {
        ASSERT_EQ(fusion.volume().at(x, y, z).w, before.at(x, y, z).w);
        if (before.at(x, y, z).w) {
          ASSERT_EQ(fusion.volume().at(x, y, z).v, before.at(x, y, z).v);
        }
      }
  EXPECT_EQ(fusion.cloud_size(), 0u);
  EXPECT_TRUE(fusion.omega().empty());
}

TEST(TsdfFusion, OmegaIsSparse) {
  // One view of a wall: empty space of one weight, which collapses into few
  // nodes; the nodes follow the region's boundary, not its volume.
  TsdfFusion fusion(Params(), Eigen::Vector3d(0, 0, 0.3));
  const PinholeCamera camera = SmallCamera();
  const Isometry3 X_WC = CameraAt(Eigen::Vector3d(0, 0, -0.4));
  fusion.Integrate(PlaneDepth(camera, X_WC, Eigen::Vector3d::UnitZ(), 0.55), camera, X_WC);
  fusion.ShiftTo(fusion.volume().Center_W() + Eigen::Vector3d(2.0, 0, 0));
  const int64_t known = fusion.omega().KnownVoxels();
  EXPECT_GT(known, 50000);
  EXPECT_LT(fusion.omega().NodeCount() * 2, known) << fusion.omega().NodeCount() << " nodes";
}

TEST(TsdfFusion, ShiftsWhenTheSensorLooksAway) {
  TsdfFusion fusion(Params(), Eigen::Vector3d(0, 0, 0.3));
  const PinholeCamera camera = SmallCamera();
  // E/2 ahead of this camera is 0.5 m from the centre > E/3.
  const Isometry3 X_WC = CameraAt(Eigen::Vector3d(0.5, 0, 0.0));
  std::vector<ElementDelta> deltas;
  fusion.Integrate(PlaneDepth(camera, X_WC, Eigen::Vector3d::UnitZ(), 0.4), camera, X_WC, &deltas);
  EXPECT_EQ(fusion.stats().shifts, 1);
  ASSERT_GE(deltas.size(), 1u);
  ASSERT_LE(deltas.size(), 3u) << "at most one piece of the old interior per axis";
  // Origins snap to whole blocks (Ω bricks): within half a block per axis.
  EXPECT_LT((fusion.volume().Center_W() - X_WC * Eigen::Vector3d(0, 0, kEdge / 2)).norm(),
            std::sqrt(3.0) * kBlockEdge / 2 * kE);
  // A small move does not shift.
  const Isometry3 near = CameraAt(Eigen::Vector3d(0.52, 0.01, 0.0));
  fusion.Integrate(PlaneDepth(camera, near, Eigen::Vector3d::UnitZ(), 0.4), camera, near, &deltas);
  EXPECT_EQ(fusion.stats().shifts, 1);
}

TEST(TsdfFusion, ExtractionsAcrossShiftsLeaveNoDuplicates) {
  TsdfFusion fusion = FusedSphere();
  fusion.Observe();
  const Eigen::Vector3d home = fusion.volume().Center_W();
  fusion.ShiftTo(home + Eigen::Vector3d(0.2, 0, 0));
  fusion.Observe();
  fusion.Observe();
  fusion.ShiftTo(home);
  fusion.Observe();
  for (const auto& elements : {fusion.store().Surfels(), fusion.store().Frontels()}) {
    std::set<std::array<float, 3>> positions;
    for (const auto& e : elements) positions.insert({e.position_W.x(), e.position_W.y(), e.position_W.z()});
    EXPECT_EQ(positions.size(), elements.size());
  }
  EXPECT_GT(fusion.store().surfel_count(), 500u);
}

// Σ/Φ are held once: in the fusion's element map (map elements, 28 bytes
// each, in blocks), which the service's change tracker reads instead of
// keeping a copy. Before, the fusion kept voxel key + normal (24 bytes) in
// its own store and the tracker a second copy (28 + 4 bytes of code).
TEST(TsdfFusion, SigmaPhiAreHeldOnceInTheElementMapThatTheTrackerReads) {
  TsdfFusion fusion = FusedSphere();
  map::ChangeTracker tracker(fusion.mutable_store(), map::kLayoutCompact16);
  EXPECT_EQ(&tracker.map(), &fusion.store());
  fusion.Observe();
  const std::vector<map::BlockEdit> first = tracker.TakeChanges();
  ASSERT_FALSE(first.empty());
  size_t sent = 0;
  for (const auto& edit : first) sent += edit.surfels.size() + edit.frontels.size();
  const size_t elements = fusion.store().surfel_count() + fusion.store().frontel_count();
  EXPECT_EQ(sent, elements);  // the first delta carries everything, whole
  EXPECT_GT(elements, 1000u);
  // What the tracker took is gone from the journal: nothing held twice.
  EXPECT_TRUE(fusion.mutable_store().TakeJournal().before.empty());
  // The same extraction again changes nothing and leaves no journal.
  fusion.Observe();
  EXPECT_TRUE(tracker.TakeChanges().empty());
  // A new view and the next extraction replace most blocks: they keep no
  // more room than they hold (seen failing at 45.5 bytes when a block
  // reserved room for what it held before plus what was added).
  const PinholeCamera camera = SmallCamera();
  const Eigen::Vector3d eye(0.06, 0.02, 0.05);
  fusion.Integrate(PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d(0.1, 0, 1).normalized(), 0.45), camera,
                   CameraAt(eye));
  fusion.Observe();
  EXPECT_FALSE(tracker.TakeChanges().empty());
  EXPECT_TRUE(fusion.mutable_store().TakeJournal().before.empty());
  const size_t held = fusion.store().surfel_count() + fusion.store().frontel_count();
  ASSERT_GT(held, 1000u);
  const double bytes_per_element = static_cast<double>(fusion.store().MemoryBytes()) / static_cast<double>(held);
  std::printf("Σ/Φ: %zu elements, %.1f bytes each in the element map\n", held, bytes_per_element);
  EXPECT_GE(bytes_per_element, static_cast<double>(sizeof(map::Element)));
  EXPECT_LT(bytes_per_element, 32.0);  // 28 B and the blocks' nodes
  static_assert(sizeof(map::Element) == 28, "the map element is the paper's 28 bytes");
}

/// Σ or Φ of a store in a canonical order, for comparing stores.
std::vector<std::pair<std::array<float, 4>, std::array<float, 3>>> Sorted(const std::vector<map::Element>& elements) {
  std::vector<std::pair<std::array<float, 4>, std::array<float, 3>>> out;
  for (const auto& e : elements) {
    out.push_back({{e.position_W.x(), e.position_W.y(), e.position_W.z(), e.radius_m},
                   {e.normal_W.x(), e.normal_W.y(), e.normal_W.z()}});
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(TsdfFusion, AShiftExtractsOnlyWhatLeavesAndTheNextObserveGivesWhatAWholeExtractionWould) {
  // `slab` shifts as TsdfFusion does; `whole` extracts the whole old volume
  // before each shift (Observe, then ShiftTo: what shifting did before).
  TsdfFusion slab = FusedSphere(), whole = FusedSphere();
  slab.Observe();
  whole.Observe();
  const Eigen::Vector3d home = slab.volume().Center_W();
  const PinholeCamera camera = SmallCamera();
  const Eigen::Vector3d eye(0.06, 0.02, 0.05);
  const std::vector<Eigen::Vector3d> targets = {home + Eigen::Vector3d(0.2, -0.08, 0.0),
                                                home + Eigen::Vector3d(0.05, 0.1, 0.12)};
  for (const Eigen::Vector3d& target : targets) {
    // New data in what stays, seen since the last extraction.
    const cv::Mat depth = PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d(0.1, 0, 1).normalized(), 0.45);
    slab.Integrate(depth, camera, CameraAt(eye));
    whole.Integrate(depth, camera, CameraAt(eye));
    const VoxelBox old_interior = InteriorBox(slab.volume());
    const std::vector<ElementDelta> pieces = slab.ShiftTo(target);
    whole.Observe();
    whole.ShiftTo(target);
    // The pieces: disjoint, in the old interior, everything of it the new interior does not hold.
    const VoxelBox new_interior = InteriorBox(slab.volume());
    ASSERT_FALSE(pieces.empty());
    int64_t piece_voxels = 0;
    for (const auto& p : pieces) {
      ASSERT_EQ(p.kind, ElementDelta::Kind::kBox);
      EXPECT_TRUE(old_interior.Contains(p.box.lo) && old_interior.Contains(p.box.hi));
      piece_voxels += (p.box.hi - p.box.lo + Eigen::Vector3i::Ones()).cast<int64_t>().prod();
    }
    int64_t leaving = 0;
    for (int z = old_interior.lo.z(); z <= old_interior.hi.z(); ++z)
      for (int y = old_interior.lo.y(); y <= old_interior.hi.y(); ++y)
        for (int x = old_interior.lo.x(); x <= old_interior.hi.x(); ++x) {
          const Eigen::Vector3i k(x, y, z);
          if (new_interior.Contains(k)) continue;
          ++leaving;
          int in = 0;
          for (const auto& p : pieces) in += p.box.Contains(k);
          ASSERT_EQ(in, 1) << "voxel " << k.transpose() << " leaves the interior: in exactly one piece";
        }
    EXPECT_EQ(piece_voxels, leaving);
  }
  slab.Observe();
  whole.Observe();
  EXPECT_EQ(Sorted(slab.store().Surfels()), Sorted(whole.store().Surfels()));
  EXPECT_EQ(Sorted(slab.store().Frontels()), Sorted(whole.store().Frontels()));
  EXPECT_GT(slab.store().surfel_count(), 500u);
}

// Every block of two element maps, elements in order.
void ExpectSameBlocks(const map::ElementMap& a, const map::ElementMap& b, const std::string& after) {
  ASSERT_EQ(a.blocks().size(), b.blocks().size()) << after;
  auto it = b.blocks().begin();
  for (const auto& [key, block] : a.blocks()) {
    ASSERT_EQ(key, it->first) << after;
    EXPECT_EQ(block.surfels, it->second.surfels) << after << ": block " << key[0] << " " << key[1] << " " << key[2];
    EXPECT_EQ(block.frontels, it->second.frontels) << after << ": block " << key[0] << " " << key[1] << " " << key[2];
    ++it;
  }
  EXPECT_EQ(a.surfel_count(), b.surfel_count()) << after;
  EXPECT_EQ(a.frontel_count(), b.frontel_count()) << after;
}

TEST(TsdfFusion, TheStoreTakesEachExtractionAsTheMapAppliesIt) {
  // The fusion groups its extractions by map block over its threads; a map
  // given the same deltas (ToMapDelta, ElementMap::Apply, as frontel-map
  // applies them) must hold the same blocks, element for element, in order.
  for (const int threads : {1, 3}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    VolumeParams params = Params();
    params.threads = threads;
    TsdfFusion fusion(params, Eigen::Vector3d(0, 0, 0.3));
    map::ElementMap map(kDefaultElementBlockM);
    const PinholeCamera camera = SmallCamera();
    auto fuse = [&](const Eigen::Vector3d& eye, double wall_z) {
      const cv::Mat sphere = SphereDepth(camera, CameraAt(eye), Eigen::Vector3d(0, 0, 0.4), 0.06);
      cv::Mat depth = PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d(0.1, 0, 1).normalized(), wall_z);
      sphere.copyTo(depth, sphere > 0);
      fusion.Integrate(depth, camera, CameraAt(eye));
    };
    fuse(Eigen::Vector3d(0, 0, 0), 0.55);
    fuse(Eigen::Vector3d(0.04, -0.03, 0.02), 0.5);
    const double e = fusion.volume().voxel_m();
    ElementDelta observed = fusion.Observe();
    map.Apply(ToMapDelta({&observed, 1}, e));
    ExpectSameBlocks(fusion.store(), map, "the first OBSERVE");
    // Shifts on one and on three axes (three pieces, each cleared by none of
    // the later ones), with new data in between; a re-extraction of what
    // stayed replaces blocks that already hold elements.
    for (const Eigen::Vector3d& by : {Eigen::Vector3d(0.16, 0, 0), Eigen::Vector3d(-0.09, 0.12, -0.1)}) {
      fuse(Eigen::Vector3d(0.02, 0.01, 0.03), 0.45);
      const std::vector<ElementDelta> pieces = fusion.ShiftTo(fusion.volume().Center_W() + by);
      map.Apply(ToMapDelta(pieces, e));
      ExpectSameBlocks(fusion.store(), map, "a shift");
      observed = fusion.Observe();
      map.Apply(ToMapDelta({&observed, 1}, e));
      ExpectSameBlocks(fusion.store(), map, "the OBSERVE after a shift");
    }
    // A POI sphere (the plain path where its frontels lie outside the volume).
    for (const ElementDelta& sphere : fusion.InitPois({{"p", fusion.volume().Center_W(), 0.05}}))
      map.Apply(ToMapDelta({&sphere, 1}, e));
    observed = fusion.Observe();
    map.Apply(ToMapDelta({&observed, 1}, e));
    ExpectSameBlocks(fusion.store(), map, "POI_INIT and OBSERVE");
    EXPECT_GT(map.surfel_count(), 300u);
    EXPECT_GT(map.frontel_count(), 300u);
    EXPECT_GT(map.blocks().size(), 8u);
    // The grouped path ran for the OBSERVEs and the shifts.
    EXPECT_GE(fusion.stats().store_updates_grouped, 6);
  }
}

TEST(TsdfFusion, PoiOutsideTheVolumeIsClosedByEq6Frontels) {
  // Observe empty space (a far plane), then shift away so it lives in Ω.
  TsdfFusion fusion(Params(), Eigen::Vector3d(0, 0, 0.3));
  const PinholeCamera camera = SmallCamera();
  fusion.Integrate(PlaneDepth(camera, CameraAt({0, 0, 0}), Eigen::Vector3d::UnitZ(), 0.6), camera,
                   CameraAt({0, 0, 0}));
  const Poi poi{"p", Eigen::Vector3d(0.01, 0.0, 0.3), 0.08};
  const int64_t unknown_before = fusion.UnknownInPois({poi});
  fusion.ShiftTo(Eigen::Vector3d(3.0, 0, 0.3));
  const std::vector<ElementDelta> deltas = fusion.InitPois({poi});
  ASSERT_EQ(deltas.size(), 1u);
  const auto& frontels = deltas[0].frontels;
  ASSERT_GT(frontels.size(), 300u);
  const double sphere_voxels = 4.0 / 3.0 * M_PI * std::pow(poi.radius_m / kE, 3);
  EXPECT_LT(unknown_before, sphere_voxels * 0.05);  // it was observed
  EXPECT_NEAR(static_cast<double>(fusion.UnknownInPois({poi})), sphere_voxels, 0.03 * sphere_voxels);
  const double r_f = ElementRadius(kE);
  std::mt19937 random(3);
  std::normal_distribution<double> gauss;
  int escaped = 0;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(gauss(random), gauss(random), gauss(random)).normalized();
    bool hit = false;
    for (const auto& f : frontels) {
      const Eigen::Vector3d p = (f.k.cast<double>().array() + 0.5) * kE;
      const Eigen::Vector3d n = f.n_W.cast<double>();
      ASSERT_GT(n.dot(p - poi.center_W), 0);  // away from the POI
      const double denom = n.dot(dir);
      if (std::abs(denom) < 1e-6) continue;
      const double t = n.dot(p - poi.center_W) / denom;
      if (t > 0 && t < poi.radius_m + 3 * kE && (poi.center_W + t * dir - p).norm() <= r_f) {
        hit = true;
        break;
      }
    }
    escaped += !hit;
  }
  EXPECT_EQ(escaped, 0);
  EXPECT_EQ(fusion.store().frontel_count() >= frontels.size(), true);
}

}  // namespace
}  // namespace frontel::tsdf
