// The TSDF point cloud (by 8³ brick) against a brute-force map of voxels
// under random edits: what a hash map of single voxels did.

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <stdexcept>
#include <tuple>

#include "frontel/tsdf/point_cloud.h"

namespace frontel::tsdf {
namespace {

using Oracle = std::map<std::tuple<int, int, int>, Voxel>;

bool operator==(const Voxel& a, const Voxel& b) { return a.v == b.v && a.w == b.w; }

void ExpectEqual(const TsdfPointCloud& cloud, const Oracle& oracle) {
  ASSERT_EQ(cloud.size(), oracle.size());
  Oracle seen;
  cloud.ForEachVoxel([&](const Eigen::Vector3i& k, const Voxel& v) {
    EXPECT_TRUE(seen.emplace(std::make_tuple(k.x(), k.y(), k.z()), v).second) << "voxel listed twice";
  });
  ASSERT_EQ(seen.size(), oracle.size());
  for (const auto& [k, v] : oracle) {
    ASSERT_TRUE(seen.count(k));
    EXPECT_TRUE(seen.at(k) == v);
    const Voxel* found = cloud.Find({std::get<0>(k), std::get<1>(k), std::get<2>(k)});
    ASSERT_NE(found, nullptr);
    EXPECT_TRUE(*found == v);
  }
  size_t voxels = 0;
  cloud.ForEachBrick([&](const Eigen::Vector3i&, const TsdfPointCloud::Brick& brick) {
    EXPECT_FALSE(brick.empty());
    for (size_t i = 1; i < brick.size(); ++i) EXPECT_LT(brick[i - 1].local, brick[i].local);
    voxels += brick.size();
  });
  EXPECT_EQ(voxels, oracle.size());
}

TEST(TsdfPointCloud, MatchesABruteForceMapUnderRandomEdits) {
  TsdfPointCloud cloud;
  Oracle oracle;
  std::mt19937 random(7);
  std::uniform_int_distribution<int> coord(-20, 20), op(0, 5), count(1, 40), size(0, 12);
  auto voxel = [&] { return Voxel{static_cast<int16_t>(random() % 60000 - 30000), static_cast<uint16_t>(1 + random() % 100)}; };
  for (int step = 0; step < 3000; ++step) {
    const Eigen::Vector3i k(coord(random), coord(random), coord(random));
    switch (op(random)) {
      case 0:
      case 1: {
        const Voxel v = voxel();
        cloud.Set(k, v);
        oracle[{k.x(), k.y(), k.z()}] = v;
        break;
      }
      case 2:
        cloud.Erase(k);
        oracle.erase({k.x(), k.y(), k.z()});
        break;
      case 3: {  // a brick's entries in any order, some twice: the later wins
        const Eigen::Vector3i b = TsdfPointCloud::BrickOf(k);
        TsdfPointCloud::Brick entries;
        for (int i = count(random); i > 0; --i) {
          const uint16_t local = static_cast<uint16_t>(random() % (i % 3 == 0 ? 16 : 512));
          entries.push_back({local, voxel()});
          const Eigen::Vector3i at = TsdfPointCloud::IndexOf(b, local);
          oracle[{at.x(), at.y(), at.z()}] = entries.back().voxel;
        }
        cloud.Merge(b, entries);
        break;
      }
      case 4: {
        const Eigen::Vector3i b = TsdfPointCloud::BrickOf(k);
        cloud.EraseBrick(b);
        for (auto it = oracle.begin(); it != oracle.end();) {
          const Eigen::Vector3i at(std::get<0>(it->first), std::get<1>(it->first), std::get<2>(it->first));
          it = TsdfPointCloud::BrickOf(at) == b ? oracle.erase(it) : std::next(it);
        }
        break;
      }
      case 5: {  // boxes on and off the brick grid
        const Eigen::Vector3i lo = step % 2 ? k : (TsdfPointCloud::BrickOf(k) * 8).eval();
        const Eigen::Vector3i hi = lo + Eigen::Vector3i(size(random), size(random), size(random)) +
                                   (step % 2 ? Eigen::Vector3i::Zero() : Eigen::Vector3i::Constant(7)).eval();
        Oracle taken;
        cloud.TakeBox(lo, hi, [&](const Eigen::Vector3i& at, const Voxel& v) {
          EXPECT_TRUE(taken.emplace(std::make_tuple(at.x(), at.y(), at.z()), v).second);
        });
        for (auto it = oracle.begin(); it != oracle.end();) {
          const Eigen::Vector3i at(std::get<0>(it->first), std::get<1>(it->first), std::get<2>(it->first));
          if ((at.array() >= lo.array()).all() && (at.array() <= hi.array()).all()) {
            ASSERT_TRUE(taken.count(it->first)) << "a voxel in the box was not taken";
            EXPECT_TRUE(taken.at(it->first) == it->second);
            taken.erase(it->first);
            it = oracle.erase(it);
          } else {
            ++it;
          }
        }
        EXPECT_TRUE(taken.empty()) << "a voxel outside the box (or none at all) was taken";
        break;
      }
    }
    if (step % 100 == 0) ExpectEqual(cloud, oracle);
  }
  ExpectEqual(cloud, oracle);
  EXPECT_GT(oracle.size(), 100u);
  cloud.Clear();
  EXPECT_EQ(cloud.size(), 0u);
  EXPECT_EQ(cloud.brick_count(), 0u);
}

TEST(TsdfPointCloud, BricksAreFloorDivisionsAlsoBelowZero) {
  EXPECT_EQ(TsdfPointCloud::BrickOf({-1, -8, -9}), Eigen::Vector3i(-1, -1, -2));
  EXPECT_EQ(TsdfPointCloud::BrickOf({0, 7, 8}), Eigen::Vector3i(0, 0, 1));
  EXPECT_EQ(TsdfPointCloud::IndexOf({-1, 0, 2}, 7 + 8 * 2 + 64 * 5), Eigen::Vector3i(-1, 2, 21));
  TsdfPointCloud cloud;
  cloud.Set({-1, -1, -1}, Voxel{5, 1});
  cloud.Set({0, 0, 0}, Voxel{6, 2});
  EXPECT_EQ(cloud.brick_count(), 2u);
  EXPECT_EQ(cloud.Find({-1, -1, -1})->v, 5);
  EXPECT_EQ(cloud.Find({-1, -1, 0}), nullptr);
}

TEST(TsdfPointCloud, MergeRefusesAnEntryOutsideItsBrick) {
  TsdfPointCloud cloud;
  EXPECT_THROW(cloud.Merge({0, 0, 0}, {{512, Voxel{1, 1}}}), std::invalid_argument);
  EXPECT_EQ(cloud.size(), 0u);
}

}  // namespace
}  // namespace frontel::tsdf
