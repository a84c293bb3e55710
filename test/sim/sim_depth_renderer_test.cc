// The EGL depth camera against per-pixel ray casting of analytic shapes
// (noise off): a plane facing the camera, a steep oblique plane (which a
// half-pixel error in the projection would miss by several mm), a sphere,
// and the sensor range. Runs on Mesa llvmpipe.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "frontel/common/geometry.h"
#include "frontel/gl/gl_context.h"
#include "frontel/sim/depth_camera.h"
#include "frontel/sim/depth_noise.h"
#include "frontel/sim_world/depth_renderer.h"
#include "frontel/sim_world/mesh_tools.h"
#include "frontel/sim_world/procedural_meshes.h"
#include "frontel/sim_world/scene_loader.h"
#include "support/test_support.h"

namespace frontel::sim {
namespace {

constexpr double kDepthTolerance = 1e-3;  // m, the "exact within 1 mm"
constexpr double kGrazingCos = 0.05;      // sphere: rays this grazing may see the facets' silhouette

PinholeCamera Camera() {
  PinholeCamera c;  // 640 x 480, F = 528, range 0.5-4 m
  c.cx = 318.7;     // off-centre principal point: catches a transposed or mirrored projection
  c.cy = 241.2;
  return c;
}

// A camera above the table looking at an angle, not along a world axis.
Eigen::Isometry3d CameraPose() {
  return LookAt(Eigen::Vector3d(0.2, -0.3, 1.5), Eigen::Vector3d(0.9, 0.1, 0.7), 0.3);
}

// A square of side `size` in the plane z_O = 0, both windings, in O.
Mesh Square(double size) {
  Mesh m;
  const float h = static_cast<float>(size / 2);
  m.vertices = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

Scene OneObject(const Mesh& mesh, const Eigen::Isometry3d& X_WO) {
  Scene scene;
  scene.name = "analytic";
  scene.objects.push_back(SceneObject{"shape", mesh, X_WO, false});
  return scene;
}

DepthRenderer& Renderer() {
  static DepthRenderer renderer(Camera());
  return renderer;
}

// Compares the render with depth_of(ray_C) (0 = no hit, <0 = don't care).
template <class F>
void ExpectMatches(const cv::Mat& depth, F depth_of, int min_valid) {
  const PinholeCamera c = Camera();
  ASSERT_EQ(depth.type(), CV_32FC1);
  ASSERT_EQ(depth.rows, c.height);
  ASSERT_EQ(depth.cols, c.width);
  int valid = 0, compared = 0;
  double worst = 0;
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      double expected = depth_of(c.Unproject(u, v, 1.0));
      if (expected < 0) continue;
      if (expected > 0 && (expected < c.min_range_m || expected > c.max_range_m)) expected = 0;
      const double got = depth.at<float>(v, u);
      ++compared;
      if (expected == 0) {
        ASSERT_EQ(got, 0.0) << "pixel " << u << "," << v;
        continue;
      }
      ASSERT_GT(got, 0.0) << "pixel " << u << "," << v << " expected " << expected;
      worst = std::max(worst, std::abs(got - expected));
      ASSERT_NEAR(got, expected, kDepthTolerance) << "pixel " << u << "," << v;
      ++valid;
    }
  }
  EXPECT_GE(valid, min_valid);
  EXPECT_GT(compared, c.width * c.height * 9 / 10);
  ::testing::Test::RecordProperty("worst_error_m", std::to_string(worst));
}

TEST(DepthRendererTest, PlaneFacingTheCamera) {
  // A 3 m square at z_C = 1.7, seen from an arbitrary world pose.
  const Eigen::Isometry3d X_WC = CameraPose();
  Eigen::Isometry3d X_CO = Eigen::Isometry3d::Identity();
  X_CO.translation() = Eigen::Vector3d(0.1, -0.05, 1.7);
  Renderer().SetScene(OneObject(Square(3.0), X_WC * X_CO));
  const cv::Mat depth = Renderer().Render(X_WC);
  ExpectMatches(
      depth, [](const Eigen::Vector3d& ray) { return 1.7 + 0 * ray.z(); }, 640 * 480);
}

TEST(DepthRendererTest, SteepObliquePlaneIsExactAtPixelCentres) {
  for (double tilt_deg : {45.0, 70.0}) {
    SCOPED_TRACE(tilt_deg);
    const Eigen::Isometry3d X_WC = CameraPose();
    Eigen::Isometry3d X_CO = Eigen::Isometry3d::Identity();
    X_CO.linear() = (Eigen::AngleAxisd(tilt_deg * std::numbers::pi / 180, Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()))
                        .toRotationMatrix();
    X_CO.translation() = Eigen::Vector3d(0.05, 0.02, 1.5);
    const double size = 6.0;
    Renderer().SetScene(OneObject(Square(size), X_WC * X_CO));
    const cv::Mat depth = Renderer().Render(X_WC);
    const Eigen::Vector3d n_C = X_CO.linear().col(2), p_C = X_CO.translation();
    ExpectMatches(
        depth,
        [&](const Eigen::Vector3d& ray) {
          const double t = n_C.dot(p_C) / n_C.dot(ray);
          const Eigen::Vector3d q_O = X_CO.inverse() * (t * ray);
          if (t <= 0 || std::abs(q_O.x()) > size / 2 || std::abs(q_O.y()) > size / 2) return 0.0;
          // Pixels on the square's border could go either way.
          if (std::abs(std::abs(q_O.x()) - size / 2) < 0.02 || std::abs(std::abs(q_O.y()) - size / 2) < 0.02)
            return -1.0;
          return t * ray.z();
        },
        640 * 480 / 4);
  }
}

TEST(DepthRendererTest, SphereMatchesRayCasting) {
  // Facets lie inside the sphere, so no pixel that misses the sphere may
  // hit the mesh; elsewhere the chord error (R (1 - cos(pi / 256)) = 20 um)
  // grows as 1 / cos(incidence) towards the silhouette.
  const double radius = 0.35;
  SphereParams params;
  params.radius_m = radius;
  params.segments = 256;
  params.rings = 128;
  const Eigen::Isometry3d X_WC = CameraPose();
  const Eigen::Vector3d centre_C(-0.1, 0.08, 1.6);
  Eigen::Isometry3d X_CO = Eigen::Isometry3d::Identity();
  X_CO.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X_CO.translation() = centre_C - X_CO.linear() * Eigen::Vector3d(0, 0, radius);  // O is at the bottom
  Renderer().SetScene(OneObject(MakeSphere(params), X_WC * X_CO));
  const cv::Mat depth = Renderer().Render(X_WC);
  ExpectMatches(
      depth,
      [&](const Eigen::Vector3d& ray) {
        const Eigen::Vector3d d = ray.normalized();
        const double b = d.dot(centre_C);
        const double disc = b * b - (centre_C.squaredNorm() - radius * radius);
        if (disc < 0) return 0.0;
        const double t = b - std::sqrt(disc);
        const Eigen::Vector3d hit = t * d;
        const double cos_incidence = std::abs((hit - centre_C).normalized().dot(d));
        if (cos_incidence < kGrazingCos) return -1.0;
        return hit.z();
      },
      10000);
}

TEST(DepthRendererTest, RangeAndOcclusion) {
  // A near square (0.3 m, nearer than the 0.5 m minimum) hides a far plane
  // behind it and returns nothing itself; the far plane beyond 4 m is
  // clipped too; a plane at 2 m returns.
  const Eigen::Isometry3d X_WC = CameraPose();
  Scene scene;
  for (const auto& [z, size] : {std::pair{0.3, 0.1}, {2.0, 2.0}, {5.0, 20.0}}) {
    Eigen::Isometry3d X_CO = Eigen::Isometry3d::Identity();
    X_CO.translation() = Eigen::Vector3d(0, 0, z);
    scene.objects.push_back(SceneObject{"square", Square(size), X_WC * X_CO, false});
  }
  Renderer().SetScene(scene);
  const cv::Mat depth = Renderer().Render(X_WC);
  const PinholeCamera c = Camera();
  ExpectMatches(
      depth,
      [&](const Eigen::Vector3d& ray) {
        const Eigen::Vector2d at_near = 0.3 * ray.head<2>(), at_mid = 2.0 * ray.head<2>();
        const double margin = 0.01;
        if (std::abs(at_near.cwiseAbs().maxCoeff() - 0.05) < margin * 0.3) return -1.0;
        if (at_near.cwiseAbs().maxCoeff() < 0.05) return 0.0;  // too near: no return, and it occludes
        if (std::abs(at_mid.cwiseAbs().maxCoeff() - 1.0) < margin * 2) return -1.0;
        if (at_mid.cwiseAbs().maxCoeff() < 1.0) return 2.0;
        return 0.0;  // beyond max range
      },
      1000);
  EXPECT_EQ(depth.at<float>(static_cast<int>(c.cy), static_cast<int>(c.cx)), 0.0f);
}

TEST(DepthRendererTest, MovesObjectsAndConvertsToMillimetres) {
  const Eigen::Isometry3d X_WC = CameraPose();
  Eigen::Isometry3d X_CO = Eigen::Isometry3d::Identity();
  X_CO.translation() = Eigen::Vector3d(0, 0, 1.0);
  Renderer().SetScene(OneObject(Square(4.0), X_WC * X_CO));
  X_CO.translation().z() = 1.2346;
  Renderer().SetObjectPose(0, X_WC * X_CO);
  const cv::Mat mm = DepthToMillimetres(Renderer().Render(X_WC));
  EXPECT_EQ(mm.at<uint16_t>(100, 100), 1235);
  EXPECT_THROW(Renderer().SetObjectPose(5, X_WC), std::out_of_range);
}

TEST(DepthRendererTest, RendersTheShippedScenario) {
  // From 0.8 m off each POI, looking at it (as the NBV views do): the ray
  // through the principal point stops at an object or, at the latest, at
  // the table top under the POI; nothing is NaN.
  const Scene scene = LoadScene(test::SourceDir() + "/config/scenes/scenario1.yaml");
  Renderer().SetScene(scene);
  const double table_top_z = 0.75;
  for (const auto& poi : scene.pois) {
    const Eigen::Vector3d eye = poi.center_W + 0.8 * Eigen::Vector3d(-0.6, -0.2, 0.6).normalized();
    const Eigen::Isometry3d X_WC = LookAt(eye, poi.center_W);
    const cv::Mat depth = Renderer().Render(X_WC);
    EXPECT_EQ(cv::countNonZero(depth != depth), 0) << poi.name;
    EXPECT_GT(cv::countNonZero(depth > 0), 640 * 480 / 2) << poi.name;
    const Eigen::Vector3d axis_W = X_WC.linear().col(2);
    const double to_table = (table_top_z - eye.z()) / axis_W.z();
    const double centre = depth.at<float>(static_cast<int>(Camera().cy), static_cast<int>(Camera().cx));
    EXPECT_GT(centre, Camera().min_range_m) << poi.name;
    EXPECT_LT(centre, to_table + 0.01) << poi.name;
  }
}

TEST(DepthRendererTest, CameraFromParamsBesideAnotherContext) {
  // Params as system.yaml would give them; a second EGL context on the same
  // thread as the shared Renderer().
  const YAML::Node node = YAML::Load("{fx: 530, cx: 320.5, noise: {enabled: false}}");
  const auto params = config::Load<DepthCameraParams>(node, "camera");
  SimDepthCamera camera(params);
  EXPECT_DOUBLE_EQ(camera.camera().fx, 530.0);
  const Eigen::Isometry3d X_WC = CameraPose();
  Eigen::Isometry3d X_CO = Eigen::Isometry3d::Identity();
  X_CO.translation() = Eigen::Vector3d(0, 0, 1.5);
  camera.SetScene(OneObject(Square(4.0), X_WC * X_CO));
  Renderer().SetScene(OneObject(Square(4.0), X_WC * X_CO));
  const cv::Mat exact = camera.Capture(X_WC);
  EXPECT_EQ(cv::countNonZero(exact != 1.5f), 0);
  const cv::Mat mm = camera.CaptureMillimetres(X_WC);
  EXPECT_EQ(cv::countNonZero(mm != 1500), 0);
  EXPECT_GT(cv::countNonZero(Renderer().Render(X_WC) > 0), 0);  // the other context still works
  // The arm at rest: the true image is reused, not rendered again; a moved
  // object or pose renders anew.
  EXPECT_EQ(camera.renders(), 1);
  X_CO.translation().z() = 2.0;
  camera.SetObjectPose(0, X_WC * X_CO);
  EXPECT_EQ(cv::countNonZero(camera.Capture(X_WC) != 2.0f), 0);
  EXPECT_EQ(camera.renders(), 2);
  Eigen::Isometry3d X_WC2 = X_WC;
  X_WC2.translation().z() += 0.5;  // another pose
  camera.Capture(X_WC2);
  EXPECT_EQ(camera.renders(), 3);
  // With noise: fresh noise every frame, on the one render.
  SimDepthCamera noisy(config::Load<DepthCameraParams>(YAML::Load("{noise: {enabled: true}}"), "camera"));
  noisy.SetScene(OneObject(Square(4.0), X_WC * X_CO));
  const cv::Mat a = noisy.Capture(X_WC), b = noisy.Capture(X_WC);
  EXPECT_EQ(noisy.renders(), 1);
  EXPECT_GT(cv::countNonZero(a != b), 0) << "the noise is drawn per frame";
  EXPECT_THROW(config::Load<DepthCameraParams>(YAML::Load("{noise: {seed: -3}}"), "camera"),
               config::ConfigError);
  try {
    config::Load<DepthCameraParams>(YAML::Load("{noise: {sigma: 1}}"), "camera");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key_path(), "camera.noise.sigma");
  }
}

TEST(DepthRendererTest, ShaderErrorsThrowWithTheDriverLog) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("frontel_bad_shaders_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "sim_depth.vert")
      << "#version 450 core\nvoid main() { gl_Position = undefined_thing; }\n";
  std::ofstream(dir / "sim_depth.frag") << "#version 450 core\nout float z; void main() { z = 1.0; }\n";
  DepthRendererParams params;
  params.shader_dir = dir.string();
  try {
    DepthRenderer broken(Camera(), params);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("sim_depth.vert"), std::string::npos) << what;
    EXPECT_NE(what.find("undefined_thing"), std::string::npos) << what;
  }
  // A program without a uniform the pass sets is an error too.
  std::ofstream(dir / "sim_depth.vert") << "#version 450 core\nlayout(location = 0) in vec3 p_O;\n"
                                           "void main() { gl_Position = vec4(p_O, 1.0); }\n";
  EXPECT_THROW(DepthRenderer(Camera(), params), std::runtime_error);
  params.shader_dir = (dir / "missing").string();
  EXPECT_THROW(DepthRenderer(Camera(), params), config::ConfigError);
  std::filesystem::remove_all(dir);
}

TEST(DepthRendererTest, ShaderIncludes) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("frontel_glsl_include_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "a.frag")
      << "#version 450 core\n#include \"b.glsl\"\n#include \"b.glsl\"\nvoid main() {}\n";
  std::ofstream(dir / "b.glsl") << "float Twice(float x) { return 2.0 * x; }\n";
  const std::string source = gl::LoadShaderSource(dir.string(), "a.frag");
  EXPECT_EQ(source, "#version 450 core\nfloat Twice(float x) { return 2.0 * x; }\nvoid main() {}\n");
  EXPECT_THROW(gl::LoadShaderSource(dir.string(), "missing.frag"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace frontel::sim
