// Procedural meshes: every component closed (each edge used by exactly two
// triangles), consistently wound and facing outward (positive volume).

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "frontel/sim_world/ground_truth.h"
#include "frontel/sim_world/mesh_tools.h"
#include "frontel/sim_world/procedural_meshes.h"

namespace frontel::sim {
namespace {

// Volumes of faceted shapes differ from the analytic ones by the facets.
constexpr double kFacetVolumeTolerance = 0.02;  // relative

void ExpectClosedOutward(const Mesh& mesh, const std::string& what) {
  ASSERT_FALSE(mesh.triangles.empty()) << what;
  EXPECT_EQ(CountNonManifoldEdges(mesh), 0) << what;
  EXPECT_EQ(CountInconsistentEdges(mesh), 0) << what;
  for (const auto& t : mesh.triangles) {
    for (int i = 0; i < 3; ++i)
      ASSERT_TRUE(t[i] >= 0 && t[i] < static_cast<int>(mesh.vertices.size())) << what;
  }
  const auto parts = ConnectedComponents(mesh);
  for (size_t i = 0; i < parts.size(); ++i) {
    EXPECT_GT(SignedVolume(parts[i]), 0) << what << " component " << i;
  }
  const Eigen::AlignedBox3d box = Bounds(mesh);
  EXPECT_NEAR(box.min().z(), 0.0, 1e-6) << what << ": the object frame is at the bottom";
}

TEST(ProceduralMeshesTest, BoxIsClosedOutwardWithExactVolume) {
  const Mesh box = MakeBox(BoxParams{{0.1, 0.2, 0.3}});
  ExpectClosedOutward(box, "box");
  EXPECT_NEAR(SignedVolume(box), 0.1 * 0.2 * 0.3, 1e-9);
  EXPECT_NEAR(SurfaceArea(box), 2 * (0.02 + 0.03 + 0.06), 1e-6);
  EXPECT_EQ(ConnectedComponents(box).size(), 1u);
}

TEST(ProceduralMeshesTest, MugIsClosedWithCavityAndHandle) {
  const MugParams p;
  const Mesh mug = MakeMug(p);
  ExpectClosedOutward(mug, "mug");
  const auto parts = ConnectedComponents(mug);
  ASSERT_EQ(parts.size(), 2u) << "body and handle";
  const double pi = std::numbers::pi;
  const double body = pi * p.radius_m * p.radius_m * p.height_m -
                      pi * std::pow(p.radius_m - p.wall_m, 2) * (p.height_m - p.wall_m);
  EXPECT_NEAR(SignedVolume(parts[0]), body, kFacetVolumeTolerance * body);
  // The handle sticks out on +x beyond the body.
  EXPECT_GT(Bounds(parts[1]).max().x(), p.radius_m + p.handle_thickness_m);
}

TEST(ProceduralMeshesTest, BowlIsClosedAndHollow) {
  const BowlParams p;
  const Mesh bowl = MakeBowl(p);
  ExpectClosedOutward(bowl, "bowl");
  EXPECT_EQ(ConnectedComponents(bowl).size(), 1u);
  // A shell: much less volume than the solid of its outer surface.
  const double outer_cylinder = std::numbers::pi * p.radius_m * p.radius_m * p.height_m;
  EXPECT_LT(SignedVolume(bowl), 0.3 * outer_cylinder);
}

TEST(ProceduralMeshesTest, LBlockIsClosedWithExactVolume) {
  const LBlockParams p;
  const Mesh l = MakeLBlock(p);
  ExpectClosedOutward(l, "l_block");
  const double area = p.length_m * p.thickness_m + (p.height_m - p.thickness_m) * p.thickness_m;
  EXPECT_NEAR(SignedVolume(l), area * p.depth_m, 1e-9);
  const Eigen::AlignedBox3d box = Bounds(l);
  EXPECT_NEAR(box.max().z(), p.height_m, 1e-6);
  EXPECT_NEAR(box.sizes().x(), p.length_m, 1e-6);
  EXPECT_NEAR(box.sizes().y(), p.depth_m, 1e-6);
}

TEST(ProceduralMeshesTest, StackedBoxesAndShelfAreUnionsOfClosedParts) {
  const StackedBoxesParams stack_params;
  const Mesh stack = MakeStackedBoxes(stack_params);
  ExpectClosedOutward(stack, "stacked_boxes");
  EXPECT_EQ(ConnectedComponents(stack).size(), static_cast<size_t>(stack_params.count));
  const Mesh shelf = MakeShelf(ShelfParams{});
  ExpectClosedOutward(shelf, "shelf");
  EXPECT_EQ(ConnectedComponents(shelf).size(), 2u + 1u + 3u) << "sides, back, bottom + inner + top";
  EXPECT_NEAR(Bounds(shelf).max().z(), ShelfParams{}.height_m, 1e-6);
}

TEST(ProceduralMeshesTest, SphereAndCylinderApproachAnalyticVolumes) {
  const SphereParams s;
  const Mesh sphere = MakeSphere(s);
  ExpectClosedOutward(sphere, "sphere");
  const double sphere_volume = 4.0 / 3.0 * std::numbers::pi * std::pow(s.radius_m, 3);
  EXPECT_NEAR(SignedVolume(sphere), sphere_volume, kFacetVolumeTolerance * sphere_volume);
  const CylinderParams c;
  const Mesh cylinder = MakeCylinder(c);
  ExpectClosedOutward(cylinder, "cylinder");
  const double cylinder_volume = std::numbers::pi * c.radius_m * c.radius_m * c.height_m;
  EXPECT_NEAR(SignedVolume(cylinder), cylinder_volume, kFacetVolumeTolerance * cylinder_volume);
}

TEST(ProceduralMeshesTest, MirroringScaleKeepsOutwardWinding) {
  const Mesh mirrored = Scaled(MakeMug(MugParams{}), Eigen::Vector3d(-1, 2, 1));
  for (const auto& part : ConnectedComponents(mirrored)) EXPECT_GT(SignedVolume(part), 0);
}

TEST(ProceduralMeshesTest, ImpossibleDimensionsThrow) {
  MugParams mug;
  mug.wall_m = mug.radius_m;
  EXPECT_THROW(MakeMug(mug), std::invalid_argument);
  LBlockParams l;
  l.thickness_m = l.length_m;
  EXPECT_THROW(MakeLBlock(l), std::invalid_argument);
}

TEST(GroundTruthTest, SamplesLieOnTheSurfaceWithTheRequestedDensity) {
  constexpr double kSpacing = 0.005;
  constexpr uint64_t kSeed = 3;
  SphereParams params;
  params.radius_m = 0.1;
  params.segments = 256;  // facets sag R (dphi^2 + dtheta^2) / 8 = 15 um
  params.rings = 128;
  Scene scene;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  X_WO.translation() = Eigen::Vector3d(1, 0, 0.5);
  scene.objects.push_back(SceneObject{"ball", MakeSphere(params), X_WO, false});
  const auto points = SampleSceneSurface(scene, kSpacing, kSeed);
  const double expected = SurfaceArea(scene.objects[0].mesh) / (kSpacing * kSpacing);
  EXPECT_NEAR(static_cast<double>(points.size()), expected, 4 * std::sqrt(expected));
  const Eigen::Vector3d centre(1, 0, 0.6);
  for (const auto& p : points) ASSERT_NEAR((p - centre).norm(), params.radius_m, 2e-5);
  EXPECT_EQ(points, SampleSceneSurface(scene, kSpacing, kSeed));
  // A POI through the centre holds about half of a hemisphere's cap.
  const auto inside = InsidePoi(points, Poi{"top", Eigen::Vector3d(1, 0, 0.7), 0.1});
  for (const auto& p : inside) EXPECT_GE(p.z(), 0.65 - 1e-9);
  EXPECT_NEAR(static_cast<double>(inside.size()) / points.size(), 0.25,
              0.02);  // cap of height r/2: 1/4 of the area
  EXPECT_THROW(SampleSceneSurface(scene, 0.0, kSeed), std::invalid_argument);
}

}  // namespace
}  // namespace frontel::sim
