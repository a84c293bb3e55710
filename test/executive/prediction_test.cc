// Prediction against acquisition, without the bus: the simulated camera,
// frontel-tsdf's fusion and extraction, and the scorer's splatter on one
// scene. Taking the view with the best predicted gain must remove most of
// that view's gain (what SRP predicted is what the camera then sees);
// otherwise the NBV loop would pick the same view again and again.

#include <gtest/gtest.h>

#include <cstdio>

#include "../scorer/tsdf_map.h"
#include "frontel/common/view_sampling.h"
#include "frontel/executive/task_spec.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/view_image_png.h"
#include "frontel/sim/depth_camera.h"
#include "frontel/sim_world/scene_loader.h"
#include "frontel/tsdf/fusion.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

struct World {
  sim::Scene scene;
  std::unique_ptr<sim::SimDepthCamera> camera;
  std::unique_ptr<tsdf::TsdfFusion> fusion;
  double voxel_m = 0.0117;
};

World MakeWorld(const std::string& scene_name, int resolution, double voxel_m, const Eigen::Vector3d& center) {
  World w;
  w.scene = sim::LoadScene(test::SourceDir() + "/config/scenes/" + scene_name + ".yaml");
  sim::DepthCameraParams cp;
  cp.noise.enabled = getenv("NOISE") != nullptr;
  cp.renderer.shader_dir = test::SourceDir() + "/shaders";
  w.camera = std::make_unique<sim::SimDepthCamera>(cp);
  w.camera->SetScene(w.scene);
  tsdf::VolumeParams vp;
  vp.resolution = resolution;
  vp.voxel_m = voxel_m;
  w.voxel_m = voxel_m;
  w.fusion = std::make_unique<tsdf::TsdfFusion>(vp, center);
  return w;
}

void Look(World& w, const Eigen::Isometry3d& X_WC, int frames = 2) {
  const cv::Mat depth = w.camera->Capture(X_WC);
  for (int i = 0; i < frames; ++i) w.fusion->Integrate(depth, w.camera->camera(), X_WC);
}

std::vector<float> Gains(const World& w, const std::vector<scorer::View>& views, const PinholeCamera& camera) {
  w.fusion->Observe();  // the extraction OBSERVE makes (it is applied to the fusion's store)
  const auto& store = w.fusion->store();
  const auto blocks = scorer::test::BlocksFromElements(store.Surfels(), store.Frontels(), 0.25);
  return scorer::CpuSplatter(camera, 0).Score(blocks, views);
}

TEST(Prediction, TakingTheBestViewRemovesMostOfItsPredictedGain) {
  const TaskSpec task = LoadTask(test::SourceDir() + "/test/executive/e2e/task_small.yaml");
  const auto robot = test::RepositoryRobot();
  const Eigen::Isometry3d X_FC = test::RepositoryRobotParams().HandEye();
  World w = MakeWorld("test_small", 128, 0.0117, task.pois[0].center_W);
  for (const auto& q : task.initial_scan_rad) {
    Look(w, robot.Flange(Eigen::Map<const Eigen::VectorXd>(q.data(), 6)) * X_FC);
  }
  w.fusion->InitPois({task.pois[0]});
  Look(w, robot.Flange(Eigen::Map<const Eigen::VectorXd>(task.initial_scan_rad.back().data(), 6)) * X_FC);

  std::vector<scorer::View> views;
  for (const auto& v : SampleViewSphere(task.pois[0].center_W, 0, task.views)) {
    scorer::View view;
    view.X_WC = v.X_WC;
    // As the executive predicts it: where the tsdf's grid puts the volume, 2 voxels off each face.
    view.volume_center_W = w.fusion->grid().SnappedCenter(task.pois[0].center_W);
    view.volume_size_m = w.fusion->grid().PredictedEdge();
    views.push_back(view);
  }
  const PinholeCamera camera = task.virtual_camera.Camera();
  for (int round = 0; round < 3; ++round) {
    const std::vector<float> before = Gains(w, views, camera);
    const size_t best = std::max_element(before.begin(), before.end()) - before.begin();
    ASSERT_GT(before[best], 0.01f);
    // Take it: re-centred as OBSERVE does, then the real (noise-free) camera.
    w.fusion->ShiftTo(task.pois[0].center_W);
    Look(w, views[best].X_WC, 3);
    const std::vector<float> after = Gains(w, views, camera);
    std::printf("round %d: view %zu gain %.4f -> %.4f m^2\n", round, best, before[best], after[best]);
    {
      const auto& store = w.fusion->store();
      const auto blocks = scorer::test::BlocksFromElements(store.Surfels(), store.Frontels(), 0.25);
      scorer::WriteViewImagePng(scorer::CpuSplatter(camera, 0).Render(blocks, views[best]),
                                testing::TempDir() + "/prediction_round" + std::to_string(round) + ".png", 0.5, 2.0);
    }
    EXPECT_LT(after[best], 0.25f * before[best]) << "round " << round << ": view " << best;
  }
}

}  // namespace
}  // namespace frontel::executive
