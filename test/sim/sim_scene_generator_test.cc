// Scene generator: the same seed gives the same file, another seed other
// poses, and every object ends up resting on a table top.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "frontel/sim/scene_generator.h"
#include "frontel/sim_world/mesh_tools.h"
#include "frontel/sim_world/scene_loader.h"
#include "support/test_support.h"

namespace frontel::sim {
namespace {

constexpr int kSeed = 7;
// Resting gap: the hulls' collision margin plus solver penetration.
constexpr double kRestHeightTolerance = 0.004;    // m
constexpr double kPoseRoundTripTolerance = 1e-6;  // 9 digits in the file

std::string Read(const std::string& file) {
  std::ifstream in(file);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

class SceneGeneratorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("frontel_scene_gen_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Out(const std::string& name) const { return (dir_ / name).string(); }
  static std::string Input() { return test::SourceDir() + "/config/scenes/test_small.yaml"; }
  std::filesystem::path dir_;
};

TEST_F(SceneGeneratorTest, SameSeedSameFileOtherSeedOtherPoses) {
  SceneGeneratorParams params;
  params.seed = kSeed;
  GenerateScene(Input(), params, Out("a.yaml"));
  GenerateScene(Input(), params, Out("b.yaml"));
  EXPECT_EQ(Read(Out("a.yaml")), Read(Out("b.yaml")));
  params.seed = kSeed + 1;
  GenerateScene(Input(), params, Out("c.yaml"));
  EXPECT_NE(Read(Out("a.yaml")), Read(Out("c.yaml")));
}

TEST_F(SceneGeneratorTest, ObjectsRestOnTheTableAndTheFileReloads) {
  SceneGeneratorParams params;
  params.seed = kSeed;
  const Scene settled = GenerateScene(Input(), params, Out("settled.yaml"));
  EXPECT_EQ(Read(Out("settled.yaml")).find("NOT settled"), std::string::npos) << "did not come to rest";
  const Scene reloaded = LoadScene(Out("settled.yaml"));
  ASSERT_EQ(reloaded.objects.size(), settled.objects.size());
  for (size_t i = 0; i < settled.objects.size(); ++i) {
    EXPECT_TRUE(reloaded.objects[i].X_WO.isApprox(settled.objects[i].X_WO, kPoseRoundTripTolerance)) << i;
  }
  const Eigen::AlignedBox3d table = Bounds(Transformed(settled.objects[0].mesh, settled.objects[0].X_WO));
  ASSERT_TRUE(settled.objects[0].is_table);
  const Scene original = LoadScene(Input());
  for (size_t i = 1; i < settled.objects.size(); ++i) {
    const auto& object = settled.objects[i];
    if (object.is_table || object.is_wall) continue;  // the floor and the room stay where they are
    const Eigen::AlignedBox3d box = Bounds(Transformed(object.mesh, object.X_WO));
    EXPECT_NEAR(box.min().z(), table.max().z(), kRestHeightTolerance) << object.name;
    EXPECT_TRUE(table.min().x() < box.center().x() && box.center().x() < table.max().x()) << object.name;
    EXPECT_TRUE(table.min().y() < box.center().y() && box.center().y() < table.max().y()) << object.name;
    // Upright (these objects are stable on their bottoms) and moved by the
    // drop's random offset.
    EXPECT_GT((object.X_WO.linear() * Eigen::Vector3d::UnitZ()).z(), 0.999) << object.name;
    EXPECT_FALSE(object.X_WO.isApprox(original.objects[i].X_WO, 1e-6)) << object.name;
  }
}

}  // namespace
}  // namespace frontel::sim
