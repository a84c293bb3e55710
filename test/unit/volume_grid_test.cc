// The volume rule frontel-tsdf and its predictors share (VolumeGrid): known
// answers at the grid's ties, for negative coordinates, odd and even
// resolutions, the paper's volume, and bad input refused with a reason.

#include "frontel/common/volume_grid.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace frontel {
namespace {

// Half-metre voxels: every centre below is exact in binary, so ties are ties.
const VolumeGrid kEven{4, 0.5, 2};  // origins even: centres (origin + 2) 0.5, the integers
const VolumeGrid kOdd{5, 0.5, 2};   // centres (origin + 2.5) 0.5: k + 1.25

double SnapX(const VolumeGrid& grid, double x) { return grid.SnappedCenter(Eigen::Vector3d(x, 0, 0)).x(); }
int OriginX(const VolumeGrid& grid, double x) { return grid.OriginFor(Eigen::Vector3d(x, 0, 0)).x(); }

TEST(VolumeGrid, EvenResolutionSnapsToTheNearestCentre) {
  EXPECT_EQ(OriginX(kEven, 0.2), -2);
  EXPECT_EQ(SnapX(kEven, 0.2), 0.0);
  EXPECT_EQ(SnapX(kEven, 0.9), 1.0);
  EXPECT_EQ(SnapX(kEven, 3.0), 3.0);
  EXPECT_EQ(OriginX(kEven, 3.0), 4);
}

TEST(VolumeGrid, TiesGoToTheOriginFartherFromZero) {
  // 0.5 lies between the centres 0 and 1: corner (1 - 2) / 2 = -0.5 rounds to -1.
  EXPECT_EQ(OriginX(kEven, 0.5), -2);
  EXPECT_EQ(SnapX(kEven, 0.5), 0.0);
  // 1.5 between 1 and 2: corner (3 - 2) / 2 = 0.5 rounds to 1.
  EXPECT_EQ(OriginX(kEven, 1.5), 2);
  EXPECT_EQ(SnapX(kEven, 1.5), 2.0);
  // -0.5 between -1 and 0: corner (-1 - 2) / 2 = -1.5 rounds to -2.
  EXPECT_EQ(OriginX(kEven, -0.5), -4);
  EXPECT_EQ(SnapX(kEven, -0.5), -1.0);
}

TEST(VolumeGrid, NegativeCoordinates) {
  EXPECT_EQ(OriginX(kEven, -3.2), -8);
  EXPECT_EQ(SnapX(kEven, -3.2), -3.0);
  EXPECT_EQ(SnapX(kEven, -0.2), 0.0);
  EXPECT_EQ(SnapX(kEven, -0.7), -1.0);
  const Eigen::Vector3d c = kEven.SnappedCenter(Eigen::Vector3d(-3.2, 1.1, -0.7));
  EXPECT_EQ(c, Eigen::Vector3d(-3, 1, -1));
  EXPECT_EQ(kEven.OriginFor(Eigen::Vector3d(-3.2, 1.1, -0.7)), Eigen::Vector3i(-8, 0, -4));
}

TEST(VolumeGrid, OddResolutionCentresLieHalfAVoxelOff) {
  EXPECT_EQ(OriginX(kOdd, 0.0), -2);
  EXPECT_EQ(SnapX(kOdd, 0.0), 0.25);
  EXPECT_EQ(SnapX(kOdd, 1.0), 1.25);
  EXPECT_EQ(SnapX(kOdd, -1.0), -0.75);
  // Ties: -0.25 between -0.75 and 0.25, 0.75 between 0.25 and 1.25.
  EXPECT_EQ(SnapX(kOdd, -0.25), -0.75);
  EXPECT_EQ(SnapX(kOdd, 0.75), 0.25);
  // One voxel per snap: centres (k + 1.5), a tie at 0 goes to -0.5.
  const VolumeGrid odd_fine{3, 1.0, 1};
  EXPECT_EQ(SnapX(odd_fine, 0.0), -0.5);
  EXPECT_EQ(SnapX(odd_fine, 0.1), 0.5);
}

TEST(VolumeGrid, ThePapersVolume) {
  const VolumeGrid paper{512, 0.0029, 8};
  EXPECT_DOUBLE_EQ(paper.Edge(), 1.4848);
  EXPECT_DOUBLE_EQ(paper.PredictedEdge(), 508 * 0.0029);
  // 0.7 / 0.0029 - 256 = -14.6 voxels: the nearest multiple of 8 is -16.
  EXPECT_EQ(paper.OriginFor(Eigen::Vector3d(0, 0, 0.7)), Eigen::Vector3i(-256, -256, -16));
  const Eigen::Vector3d c = paper.SnappedCenter(Eigen::Vector3d(0, 0, 0.7));
  EXPECT_EQ(c.x(), 0.0);
  EXPECT_EQ(c.y(), 0.0);
  EXPECT_DOUBLE_EQ(c.z(), 240 * 0.0029);
  EXPECT_EQ(paper.ToString(), "512 voxels of 0.0029 m (1.4848 m), origin on multiples of 8 voxels");
}

TEST(VolumeGrid, ASnappedCentreIsItsOwnCentre) {
  const VolumeGrid grid{128, 0.0117, 8};
  std::mt19937 random(7);
  std::uniform_real_distribution<double> position(-3.0, 3.0);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d p(position(random), position(random), position(random));
    const Eigen::Vector3d c = grid.SnappedCenter(p);
    EXPECT_EQ(grid.SnappedCenter(c), c);
    EXPECT_EQ(grid.OriginFor(c), grid.OriginFor(p));
    EXPECT_TRUE(grid.IsSnappedCenter(c));
    EXPECT_LE((c - p).cwiseAbs().maxCoeff(), 4 * grid.voxel_m + 1e-12) << "half a snap step at most";
    EXPECT_EQ(grid.CenterOf(grid.OriginFor(p)), c);
    // Voxel 0 of the volume on a multiple of 8.
    for (int k = 0; k < 3; ++k) EXPECT_EQ(grid.OriginFor(p)[k] % 8, 0);
  }
  EXPECT_FALSE(kEven.IsSnappedCenter(Eigen::Vector3d(0.2, 0, 0)));
  EXPECT_TRUE(kEven.IsSnappedCenter(Eigen::Vector3d(1e-4 * 0.5, 0, 1)));   // a ten-thousandth of a voxel off
  EXPECT_FALSE(kEven.IsSnappedCenter(Eigen::Vector3d(1e-2 * 0.5, 0, 1)));  // a hundredth
  EXPECT_FALSE(kEven.IsSnappedCenter(Eigen::Vector3d(std::nan(""), 0, 0)));
  EXPECT_FALSE(kEven.IsSnappedCenter(Eigen::Vector3d(1e300, 0, 0)));
}

TEST(VolumeGrid, BadGridsAndCentresAreRefusedWithAReason) {
  auto refused = [](const VolumeGrid& grid, const std::string& needle) {
    try {
      grid.Validate();
      ADD_FAILURE() << "accepted " << grid.ToString();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused({0, 0.01, 8}, "voxels 0");
  refused({64, 0, 8}, "voxel_m 0");
  refused({64, std::numeric_limits<double>::quiet_NaN(), 8}, "voxel_m nan");
  refused({64, 0.01, 0}, "snap_voxels 0");
  EXPECT_NO_THROW(VolumeGrid({5, 0.5, 2}).Validate());
  try {
    kEven.OriginFor(Eigen::Vector3d(0, std::nan(""), 0));
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
  }
  try {
    kEven.OriginFor(Eigen::Vector3d(0, 0, 1e12));
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("is beyond the reach of the grid (4 voxels of 0.5 m"),
              std::string::npos)
        << e.what();
  }
}

// frontel-tsdf's placement before the rule moved to common (Eigen's array
// round over the corner in blocks of 8): the same origins, so the tsdf's
// behaviour did not change.
TEST(VolumeGrid, MatchesTheTsdfsFormerPlacement) {
  for (const auto& [voxels, voxel_m] :
       {std::pair{512, 0.0029}, std::pair{128, 0.0117}, std::pair{64, 0.01}}) {
    const VolumeGrid grid{voxels, voxel_m, 8};
    std::mt19937 random(11);
    std::uniform_real_distribution<double> position(-5.0, 5.0);
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d p(position(random), position(random), position(random));
      const Eigen::Vector3d corner = (p / voxel_m).array() - voxels / 2.0;
      const Eigen::Vector3i former = ((corner / 8).array().round() * 8).cast<int>();
      ASSERT_EQ(grid.OriginFor(p), former) << p.transpose();
    }
  }
}

}  // namespace
}  // namespace frontel
