// The NBV task's state machine on memq:// against in-process stand-ins for
// the arm, the tsdf and the scorer, and a real map server: a lost
// SCORE_RESULT is retried with the same request id, an infeasible best
// candidate gives way to the next, progress is saved and a new executive
// resumes from it, a report is written, and TASK_STATUS shows the view
// being taken (what frontel-scorer report-renders renders). The views are
// predicted in the volume grid the fake tsdf announces in TSDF_STATUS.

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "frontel/arm_status_t.hpp"
#include "frontel/base_move_t.hpp"
#include "frontel/base_state_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/map_codec.h"
#include "frontel/candidate_views_t.hpp"
#include "frontel/collision_map_t.hpp"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/executive/candidate_order.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "frontel/map_block_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_status_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "services/executive/service/nbv_task.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;
constexpr double kBlockSizeM = 0.25;
/// The grid the fake tsdf announces (nbv_bus_test's volume).
const VolumeGrid kGrid{128, 0.0117, 8};

/// The arm, the tsdf and the scorer as the executive sees them on the bus.
class FakeSystem {
 public:
  FakeSystem(Bus& bus, const SystemConfig& system, const robot::RobotModel& robot)
      : bus_(bus), ch_(system.channels), robot_(robot), q_(Eigen::VectorXd::Zero(robot.num_joints())) {
    q_ << 0.0, -0.3, -0.3, 0.0, 1.64, 0.0;
    bus_.AddTimer(0.02, [this] { PublishJoints(); });
    bus_.AddTimer(0.1, [this] {
      if (announce_volume) PublishTsdfStatus();
    });
    bus_.Subscribe<joint_trajectory_t>(ch_.arm_trajectory, [this](const joint_trajectory_t& t, const MessageInfo&) {
      ++trajectories;
      const auto& last = t.points.back();
      q_ = Eigen::Map<const Eigen::VectorXd>(last.positions.data(), last.num_joints);
      arm_status_t s{};
      s.utime = NowUtime();
      s.trajectory_id = t.trajectory_id;
      s.state = arm_status_t::STATE_DONE;
      bus_.Publish(ch_.arm_status, s);
    });
    bus_.Subscribe<base_move_t>(ch_.base_move, [this](const base_move_t& m, const MessageInfo&) {
      base_move_ids.push_back(m.move_id);
      if (base_move_ids.size() == 1) return;  // the first BASE_MOVE is lost on the way
      base_state_t b{};
      b.utime = b.since_utime = NowUtime();
      b.move_id = m.move_id;
      b.state = reject_base_moves ? base_state_t::STATE_REJECTED : base_state_t::STATE_DONE;
      b.reason = reject_base_moves ? "the base is parked" : "";
      b.X_WB = m.X_WB;
      if (!reject_base_moves) base_poses.push_back(PoseFromLcm(m.X_WB));
      bus_.Publish(ch_.base_state, b);
    });
    bus_.Subscribe<poi_init_t>(ch_.poi_init, [this](const poi_init_t& r, const MessageInfo&) {
      ++poi_inits;
      Ack(r.request_id, request_ack_t::REQUEST_POI_INIT, PublishDelta(), 1000);
    });
    bus_.Subscribe<observe_t>(ch_.observe, [this](const observe_t& r, const MessageInfo&) {
      ++observes;
      if (r.recenter)
        observe_centers.emplace_back(r.volume_center_W[0], r.volume_center_W[1], r.volume_center_W[2]);
      if (failed_observes < fail_observes) {
        // Short of frames at rest, as frontel-tsdf on a loaded machine.
        ++failed_observes;
        request_ack_t a{};
        a.utime = NowUtime();
        a.request_id = r.request_id;
        a.request_type = request_ack_t::REQUEST_OBSERVE;
        a.responder = "fake-tsdf";
        a.status = request_ack_t::STATUS_FAILED;
        a.error = "OBSERVE " + std::to_string(r.request_id) + ": only 0 of 3 frames at rest after 10 s";
        bus_.Publish(ch_.tsdf_ack, a);
        return;
      }
      unknown_ -= 100;
      const int64_t delta = PublishDelta();
      PublishCollisionMap(r.request_id);
      Ack(r.request_id, request_ack_t::REQUEST_OBSERVE, delta, unknown_);
    });
    bus_.Subscribe<score_request_t>(ch_.score_request, [this](const score_request_t& r, const MessageInfo&) {
      ++score_requests_seen[r.request_id];
      for (int i = 0; i < r.num_views; ++i) {
        score_centers.emplace_back(r.volume_center_W[i][0], r.volume_center_W[i][1], r.volume_center_W[i][2]);
        score_sizes.push_back(r.volume_size_m[i]);
      }
      if (drop_first_score_request && score_requests_seen[r.request_id] == 1) return;  // lost on the way
      score_result_t out{};
      out.utime = NowUtime();
      out.request_id = r.request_id;
      out.scorer_id = "fake-scorer";
      out.method = r.method;
      out.backend = "cpu";
      out.shard_index = 0;
      out.num_shards = 1;
      out.status = score_result_t::STATUS_OK;
      out.num_views = r.num_views;
      for (int i = 0; i < r.num_views; ++i) {
        out.view_indices.push_back(i);
        out.gains.push_back(i == best_view ? 1.0f : i == second_view ? 0.5f : 0.001f);
      }
      out.num_phases = 1;
      out.phase_names = {"render"};
      out.phase_seconds = {0.01f};
      bus_.Publish(ch_.score_result, out);
    });
  }

  int best_view = -1, second_view = -1;
  std::vector<int64_t> base_move_ids;        ///< every BASE_MOVE heard
  std::vector<Eigen::Isometry3d> base_poses; ///< where the base was placed
  bool reject_base_moves = false;
  bool drop_first_score_request = true;
  std::map<int64_t, int> score_requests_seen;
  int trajectories = 0, poi_inits = 0, observes = 0;
  int fail_observes = 0, failed_observes = 0;  ///< answer the first fail_observes OBSERVEs failed
  bool announce_volume = true;                 ///< TSDF_STATUS of kGrid every 0.1 s
  std::vector<Eigen::Vector3d> score_centers, observe_centers;  ///< volume centres asked for
  std::vector<float> score_sizes;

 private:
  void PublishTsdfStatus() {
    tsdf_status_t s{};
    s.utime = NowUtime();
    s.tsdf_id = "fake-tsdf";
    s.resolution = kGrid.voxels;
    s.voxel_m = kGrid.voxel_m;
    s.snap_voxels = kGrid.snap_voxels;
    bus_.Publish(ch_.tsdf_status, s);
  }

  void PublishJoints() {
    joint_state_t s{};
    s.utime = NowUtime();
    s.num_joints = robot_.num_joints();
    s.names = robot_.joint_names();
    s.position.assign(q_.data(), q_.data() + q_.size());
    s.velocity.assign(q_.size(), 0.0);
    bus_.Publish(ch_.joint_state, s);
  }

  /// A few elements, so the map version moves and the replica has something.
  int64_t PublishDelta() {
    map::MapDelta d;
    d.source = "fake-tsdf";
    d.delta_id = ++delta_id_;
    for (int i = 0; i < 20; ++i) {
      map::Element e;
      e.position_W = Eigen::Vector3f(0.8f + 0.01f * i, 0.0f, 0.78f);
      e.radius_m = 0.005f;
      d.surfels.push_back(e);
    }
    for (const auto& c : map::EncodeDelta(d, kBlockSizeM, map_block_t::LAYOUT_FLOAT32, 64 * 1024, NowUtime())) {
      bus_.Publish(ch_.map_delta, c);
    }
    return d.delta_id;
  }

  void PublishCollisionMap(int64_t observe_id) {
    octomap::OcTree tree(0.05);  // nothing occupied: only the fixtures block
    std::ostringstream out;
    tree.writeBinaryConst(out);
    const std::string data = out.str();
    collision_map_t m{};
    m.utime = NowUtime();
    m.observe_request_id = observe_id;
    m.resolution_m = 0.05;
    m.data.assign(data.begin(), data.end());
    m.data_size = static_cast<int32_t>(m.data.size());
    bus_.Publish(ch_.collision_map, m);
  }

  void Ack(int64_t id, int8_t type, int64_t delta, int64_t unknown) {
    request_ack_t a{};
    a.utime = NowUtime();
    a.request_id = id;
    a.request_type = type;
    a.responder = "fake-tsdf";
    a.status = request_ack_t::STATUS_OK;
    a.delta_id = delta;
    a.frames_integrated = 2;
    a.unknown_voxels_in_pois = unknown;
    bus_.Publish(ch_.tsdf_ack, a);
  }

  Bus& bus_;
  ChannelNames ch_;
  const robot::RobotModel& robot_;
  Eigen::VectorXd q_;
  int64_t delta_id_ = 100;
  int64_t unknown_ = 5000;
};

class NbvTaskTest : public ::testing::Test {
 protected:
  NbvTaskTest()
      : robot_(test::RepositoryRobot()),
        bus_("memq://"),
        map_service_(MapParams()),
        server_(bus_, system_, map_service_, "map"),
        fakes_(bus_, system_, robot_) {
    bus_.AddTimer(0.005, [this] { server_.Pump(); });
    dir_ = testing::TempDir() + "/nbv_task_test/" + testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    task_ = LoadTask(test::SourceDir() + "/test/executive/e2e/task_small.yaml");
    task_.initial_scan_rad.clear();
    task_.max_iterations = 2;
    // Every view scored, the unreachable best one among them (the paper's
    // pipeline; the pre-filter has its own test in nbv_loop_test).
    task_.prefilter_reachable = false;
    params_.score = RetryPolicy{0.5, 3};
    params_.observe = RetryPolicy{2.0, 2};
    params_.poi_init = RetryPolicy{2.0, 2};
    params_.map_version_timeout_s = 5;
    params_.state_dir = dir_ + "/state";
    params_.report_dir = dir_ + "/reports";
  }

  static map::MapParams MapParams() {
    map::MapParams p;
    p.block_size_m = kBlockSizeM;
    p.snapshot_dir = "";
    p.status_period_s = 0.2;
    return p;
  }

  TaskWorld World() const {
    TaskWorld w;
    w.robot = &robot_;
    w.X_FC = test::RepositoryRobotParams().HandEye();
    w.fixtures = FixtureBoxes(task_.fixtures);
    return w;
  }

  /// The candidates in request order (the task's own sampling), with which
  /// of them the arm can reach at all.
  void PickViews() {
    InverseKinematics ik(robot_, test::RepositoryRobotParams().HandEye(), IkParams());
    CollisionChecker checker(robot_, CollisionParams());
    checker.SetFixtures(World().fixtures);
    Eigen::VectorXd q0(6);
    q0 << 0.0, -0.3, -0.3, 0.0, 1.64, 0.0;
    const auto views = SampleViewSphere(task_.pois[0].center_W, 0, task_.views);
    for (size_t i = 0; i < views.size(); ++i) {
      const auto solutions = ik.Solve(views[i].X_WC, q0);
      if (solutions.empty() && fakes_.best_view < 0) fakes_.best_view = static_cast<int>(i);
      bool free_goal = false;
      for (const auto& q : solutions) free_goal |= !checker.InCollision(q);
      if (free_goal && fakes_.second_view < 0 && views[i].X_WC.translation().z() > 1.0) {
        fakes_.second_view = static_cast<int>(i);
      }
    }
    ASSERT_GE(fakes_.best_view, 0) << "every view reachable: the test needs an unreachable one";
    ASSERT_GE(fakes_.second_view, 0) << "no reachable view above the table";
  }

  robot::RobotModel robot_;
  SystemConfig system_;
  Bus bus_;
  map::MapService map_service_;
  map::MapServerNode server_;
  FakeSystem fakes_;
  std::string dir_;
  TaskSpec task_;
  ExecutiveParams params_;
};

TEST_F(NbvTaskTest, RetriesALostScoreResultAndTakesTheNextCandidateWhenTheBestIsInfeasible) {
  PickViews();
  std::vector<task_status_t> statuses;
  bus_.Subscribe<task_status_t>(system_.channels.task_status,
                                [&](const task_status_t& s, const MessageInfo&) { statuses.push_back(s); });
  NbvTask task(bus_, system_.channels, task_, params_, World());
  const TaskProgress p = task.Run(false);

  EXPECT_TRUE(p.finished);
  ASSERT_EQ(p.iterations.size(), 2u) << p.stop_reason;
  for (const auto& r : p.iterations) {
    EXPECT_EQ(r.chosen_view, fakes_.second_view);
    EXPECT_EQ(r.attempts, 2) << "the unreachable best view first, then the next";
    EXPECT_EQ(r.failures.at("no IK solution"), 1);
    EXPECT_FLOAT_EQ(static_cast<float>(r.best_gain), 1.0f);
    EXPECT_EQ(r.q.size(), 6u);
    EXPECT_GT(r.map_version, 0);
    EXPECT_GT(r.surfels, 0) << "the map size from MAP_STATUS";
    EXPECT_EQ(r.frontels, 0);
  }
  EXPECT_EQ(p.iterations[0].unknown_voxels, 4800);
  EXPECT_EQ(p.iterations[1].unknown_voxels, 4700);
  // Every request was lost once and answered on the retry, under the same id.
  ASSERT_EQ(fakes_.score_requests_seen.size(), 2u);
  for (const auto& [id, n] : fakes_.score_requests_seen) EXPECT_EQ(n, 2) << "request " << id;
  EXPECT_EQ(fakes_.poi_inits, 1);
  EXPECT_EQ(fakes_.observes, 3);  // the first view and two more
  EXPECT_EQ(fakes_.trajectories, 2);
  // Every view predicted in the volume the announced grid centres on the POI,
  // 2 voxels off each face, and the views' OBSERVEs re-centre it there.
  const Eigen::Vector3d center = kGrid.SnappedCenter(task_.pois[0].center_W);
  ASSERT_NE(center, task_.pois[0].center_W) << "the test needs a POI off the grid";
  ASSERT_FALSE(fakes_.score_centers.empty());
  for (const auto& c : fakes_.score_centers) EXPECT_EQ(c, center);
  for (float size : fakes_.score_sizes) EXPECT_EQ(size, static_cast<float>((128 - 4) * 0.0117));
  ASSERT_EQ(fakes_.observe_centers.size(), 2u);
  for (const auto& c : fakes_.observe_centers) EXPECT_EQ(c, center);

  bus_.SpinFor(0.05);
  ASSERT_FALSE(statuses.empty());
  EXPECT_EQ(statuses.back().state, task_status_t::STATE_DONE);
  EXPECT_EQ(statuses.back().iteration, 2);

  std::ifstream in(p.run_folder + "/report.json");
  ASSERT_TRUE(in) << p.run_folder;
  const auto report = nlohmann::json::parse(in);
  EXPECT_EQ(report.at("method"), "srp");
  EXPECT_EQ(report.at("scenario"), "test_small");
  EXPECT_EQ(report.at("iterations"), 2);
  EXPECT_EQ(report.at("contacts"), 0);
  ASSERT_EQ(report.at("per_iteration").size(), 2u);
  for (const auto& key : {"gain", "unknown_voxels", "attempts", "phase_s"}) {
    EXPECT_TRUE(report.at("per_iteration")[0].contains(key)) << key;
  }
  for (const char* f : {"report.md", "unknown_voxels.png"}) {
    EXPECT_TRUE(fs::exists(p.run_folder + "/" + f)) << f;
  }
  EXPECT_FALSE(fs::exists(p.run_folder + "/map_0.png")) << "the map renders are frontel-scorer report-renders'";

  // TASK_STATUS: the POIs always; the map version of the last completed
  // view; while a view is taken, the view itself, scored on the map before it.
  for (const auto& s : statuses) {
    ASSERT_EQ(s.num_pois, 1);
    EXPECT_EQ(s.pois[0].name, task_.pois[0].name);
  }
  std::map<int, task_status_t> targets;  // by the view taken: iteration + 1
  std::map<int, int64_t> map_versions;   // by iteration
  for (const auto& s : statuses) {
    if (s.has_target) targets[s.iteration + 1] = s;
    if (s.map_version >= 0) {
      auto [it, fresh] = map_versions.emplace(s.iteration, s.map_version);
      EXPECT_EQ(it->second, s.map_version) << "the map version of view " << s.iteration << " changed";
    } else {
      EXPECT_EQ(s.iteration, 0) << "no map version after a view";
    }
  }
  ASSERT_EQ(map_versions.size(), 3u) << "the first view and two more";
  EXPECT_EQ(map_versions.at(1), p.iterations[0].map_version);
  EXPECT_EQ(map_versions.at(2), p.iterations[1].map_version);
  ASSERT_EQ(targets.size(), 2u);
  for (const auto& [view, s] : targets) {
    EXPECT_EQ(s.target_view, fakes_.second_view) << "the executed view, not the unreachable best";
    EXPECT_EQ(s.target_poi, task_.pois[0].name);
    EXPECT_FLOAT_EQ(s.target_gain, 0.5f);
    EXPECT_EQ(s.target_map_version, map_versions.at(view - 1)) << "scored on the map after the view before";
    const Eigen::Isometry3d X_WC = PoseFromLcm(s.target_X_WC);
    const Eigen::Isometry3d expected = SampleViewSphere(task_.pois[0].center_W, 0, task_.views)[fakes_.second_view].X_WC;
    EXPECT_LT((X_WC.translation() - expected.translation()).norm(), 1e-9);
    EXPECT_TRUE(X_WC.linear().isApprox(expected.linear(), 1e-9));
    EXPECT_EQ(s.target_intrinsics.width, task_.virtual_camera.width);
    EXPECT_EQ(s.target_intrinsics.fx, task_.virtual_camera.f_px);
    EXPECT_GT(s.target_volume_size_m, 0.0f);
    EXPECT_LT(std::abs(s.target_volume_center_W[2] - task_.pois[0].center_W.z()), 0.05);
  }
  EXPECT_FALSE(statuses.back().has_target) << "the last view was done";
}

TEST_F(NbvTaskTest, ANewExecutiveResumesAfterTheLastCompletedView) {
  PickViews();
  fakes_.drop_first_score_request = false;
  int views_before_crash = 0;
  {
    NbvTask task(bus_, system_.channels, task_, params_, World());
    // The executive "crashes" right after its first view.
    task.on_iteration = [&](const IterationRecord& r) {
      views_before_crash = r.iteration;
      throw std::runtime_error("simulated crash");
    };
    EXPECT_THROW(task.Run(true), std::runtime_error);
  }
  EXPECT_EQ(views_before_crash, 1);
  const int poi_inits = fakes_.poi_inits;
  NbvTask task(bus_, system_.channels, task_, params_, World());
  const TaskProgress p = task.Run(true);
  EXPECT_TRUE(p.finished);
  EXPECT_EQ(p.restarts, 1);
  EXPECT_EQ(p.stop_reason, "reached " + std::to_string(task_.max_iterations) + " views")
      << "the crash that ended the first run is not why the task stopped";
  ASSERT_EQ(p.iterations.size(), 2u);
  EXPECT_EQ(p.iterations[0].iteration, 1);
  EXPECT_EQ(p.iterations[1].iteration, 2);
  EXPECT_EQ(fakes_.poi_inits, poi_inits) << "POIs are not cleared again on resuming";
  EXPECT_EQ(fakes_.trajectories, 2);
}

TEST_F(NbvTaskTest, AFailedObserveIsSentAgainAndTooManyFailTheTask) {
  PickViews();
  fakes_.drop_first_score_request = false;
  fakes_.fail_observes = 2;  // the first view's OBSERVE fails twice: the third try succeeds
  {
    NbvTask task(bus_, system_.channels, task_, params_, World());
    const TaskProgress p = task.Run(false);
    EXPECT_TRUE(p.finished) << p.stop_reason;
    EXPECT_EQ(p.iterations.size(), 2u);
    EXPECT_EQ(fakes_.observes, 5);  // 2 failed + the first view + two more
  }
  // More failures in a row than observe_failed_retries: the task fails, saying why.
  fs::remove_all(dir_);
  fakes_.fail_observes = fakes_.failed_observes + params_.observe_failed_retries + 1;
  NbvTask task(bus_, system_.channels, task_, params_, World());
  try {
    task.Run(false);
    ADD_FAILURE() << "the task went on without an OBSERVE";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("frames at rest"), std::string::npos) << e.what();
  }
}

TEST_F(NbvTaskTest, TheRandomBaselineTriesTheViewsInItsSeededOrderWithoutScoring) {
  std::vector<candidate_views_t> announced;
  bus_.Subscribe<candidate_views_t>(system_.channels.candidate_views,
                                    [&](const candidate_views_t& v, const MessageInfo&) { announced.push_back(v); });
  task_.method = "random";
  task_.seed = 7;
  NbvTask task(bus_, system_.channels, task_, params_, World());
  const TaskProgress p = task.Run(false);
  EXPECT_TRUE(p.finished) << p.stop_reason;
  ASSERT_EQ(p.iterations.size(), 2u) << p.stop_reason;
  EXPECT_TRUE(fakes_.score_requests_seen.empty()) << "random asks no scorer";
  std::set<size_t> taken;
  for (const auto& r : p.iterations) {
    // The chosen view is the first feasible one of the seeded order: every
    // one before it was tried and refused.
    const auto order = RandomOrder(task.candidates().size(), 7, r.iteration, taken);
    const auto at = std::find(order.begin(), order.end(), static_cast<size_t>(r.chosen_view));
    ASSERT_NE(at, order.end()) << "view " << r.chosen_view << " not in the order (taken before?)";
    EXPECT_EQ(r.attempts, (at - order.begin()) + 1);
    int refused = 0;
    for (const auto& [why, n] : r.failures) refused += n;
    EXPECT_EQ(refused, r.attempts - 1);
    taken.insert(static_cast<size_t>(r.chosen_view));
  }
  EXPECT_NE(p.iterations[0].chosen_view, p.iterations[1].chosen_view) << "a view is not taken twice";
  bus_.SpinFor(0.05);
  ASSERT_EQ(announced.size(), 2u) << "CANDIDATE_VIEWS before each view's choice";
  EXPECT_EQ(announced[0].method, "random");
  ASSERT_EQ(announced[0].num_views, static_cast<int32_t>(task.candidates().size()));
  for (size_t i = 0; i < task.candidates().size(); ++i) {
    EXPECT_TRUE(PoseFromLcm(announced[0].X_WC[i]).isApprox(task.candidates()[i].view.X_WC, 1e-12));
    EXPECT_EQ(announced[0].poi_index[i], task.candidates()[i].view.poi_index);
  }
}

TEST_F(NbvTaskTest, StationsMoveTheBaseOverTheBusAndTheReportListsThem) {
  PickViews();
  params_.base_move = RetryPolicy{0.3, 3};
  TaskStation s1, s2;
  s1.name = "s1";
  s1.pois = {task_.pois[0].name};
  s1.max_views = 1;
  s2.name = "s2";  // at the same place: nothing left to serve there
  task_.stations = {s1, s2};
  NbvTask task(bus_, system_.channels, task_, params_, World());
  const TaskProgress p = task.Run(false);
  EXPECT_TRUE(p.finished) << p.stop_reason;
  EXPECT_EQ(p.stop_reason, "visited 2 stations");
  ASSERT_EQ(fakes_.base_poses.size(), 2u);
  for (const auto& X : fakes_.base_poses) EXPECT_TRUE(X.isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  ASSERT_EQ(fakes_.base_move_ids.size(), 3u) << "the lost first BASE_MOVE sent again with its id";
  EXPECT_EQ(fakes_.base_move_ids[0], fakes_.base_move_ids[1]);
  EXPECT_EQ(fakes_.poi_inits, 1);
  ASSERT_EQ(p.stations.size(), 2u);
  EXPECT_EQ(p.stations[0].views, 1);
  EXPECT_EQ(p.stations[1].stop_reason.rfind("no POI to serve", 0), 0u) << p.stations[1].stop_reason;
  std::ifstream in(fs::path(p.run_folder) / "report.json");
  const auto report = nlohmann::json::parse(in);
  ASSERT_EQ(report.at("stations").size(), 2u);
  EXPECT_EQ(report.at("stations")[0].at("views_per_poi").at(task_.pois[0].name), 1);
  EXPECT_EQ(report.at("per_iteration")[0].at("station"), 0);
}

TEST_F(NbvTaskTest, ARefusedBaseMoveFailsTheTaskNamingWhy) {
  fakes_.reject_base_moves = true;
  params_.base_move = RetryPolicy{0.3, 3};
  TaskStation s1;
  s1.name = "dock";
  task_.stations = {s1};
  NbvTask task(bus_, system_.channels, task_, params_, World());
  try {
    task.Run(false);
    FAIL() << "the task did not fail";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "station dock: base rejected: the base is parked");
  }
  EXPECT_EQ(fakes_.poi_inits, 0);
}

TEST(CandidateOrder, DecreasingGainKeepsTiesInIndexOrder) {
  EXPECT_EQ(ByDecreasingGain({0.1f, 0.5f, 0.1f, 0.9f}), (std::vector<size_t>{3, 1, 0, 2}));
}

TEST(CandidateOrder, TheRandomOrderIsASeededPermutationOfTheViewsNotTaken) {
  const std::set<size_t> taken{3, 17};
  const auto a = RandomOrder(100, 1, 1, taken);
  ASSERT_EQ(a.size(), 98u);
  std::set<size_t> unique(a.begin(), a.end());
  EXPECT_EQ(unique.size(), 98u);
  EXPECT_EQ(unique.count(3), 0u);
  EXPECT_EQ(unique.count(17), 0u);
  EXPECT_EQ(a, RandomOrder(100, 1, 1, taken)) << "the same seed and view give the same order";
  EXPECT_NE(a, RandomOrder(100, 2, 1, taken)) << "another seed, another order";
  EXPECT_NE(a, RandomOrder(100, 1, 2, taken)) << "another view, another order";
  std::vector<size_t> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_NE(a, sorted) << "shuffled";
  EXPECT_TRUE(RandomOrder(0, 1, 1, {}).empty());
}

TEST_F(NbvTaskTest, WithoutTsdfStatusTheTaskFailsNamingItAndPredictedVolumeMOverridesTheEdge) {
  PickViews();
  fakes_.drop_first_score_request = false;
  fakes_.announce_volume = false;
  params_.tsdf_status_timeout_s = 0.3;
  {
    NbvTask task(bus_, system_.channels, task_, params_, World());
    try {
      task.Run(false);
      ADD_FAILURE() << "the task scored without knowing the tsdf's volume";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("no TSDF_STATUS on TSDF_STATUS for 0.3"), std::string::npos)
          << e.what();
    }
    EXPECT_TRUE(fakes_.score_centers.empty());
  }
  // The task's edge, on the centre the announced grid gives.
  fs::remove_all(dir_);
  fakes_.announce_volume = true;
  task_.predicted_volume_m = 1.5;
  NbvTask task(bus_, system_.channels, task_, params_, World());
  const TaskProgress p = task.Run(false);
  EXPECT_TRUE(p.finished) << p.stop_reason;
  ASSERT_FALSE(fakes_.score_centers.empty());
  for (const auto& c : fakes_.score_centers) EXPECT_EQ(c, kGrid.SnappedCenter(task_.pois[0].center_W));
  for (float size : fakes_.score_sizes) EXPECT_EQ(size, 1.5f);
}

TEST(TaskConfig, BadTaskFilesNameTheKey) {
  const std::string dir = testing::TempDir() + "/task_config_test";
  fs::create_directories(dir);
  auto expect_error = [&](const std::string& text, const std::string& needle) {
    std::ofstream(dir + "/t.yaml") << text;
    try {
      LoadTask(dir + "/t.yaml");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what() << " (wanted " << needle << ")";
    }
  };
  // The POIs and the cell, as every task file must give them.
  const std::string cell =
      "pois: [{name: objects, center: [0.85, 0.0, 0.8], radius_m: 0.2}]\n"
      "fixtures: {floor_z_m: -0.01, boxes: [{name: table, size: [0.5, 0.8, 0.75], center: [0.85, 0.0, 0.375]},\n"
      "  {name: shelf, size: [0.2, 0.4, 1.0], center: [0.0, 0.9, 0.5], rpy_deg: [0, 0, 90]}]}\n";
  expect_error(cell + "method: magic\n", "method");
  expect_error(cell + "max_iterations: 0\n", "max_iterations");
  expect_error(cell + "views: {radius_m: .nan}\n", "radius_m");
  expect_error(cell + "bogus: 1\n", "bogus");
  expect_error(cell + "virtual_camera: {width: 0}\n", "width");
  // Without the simulator's scene the task must say where the POIs and fixtures are.
  expect_error("scene: test_small\nfixtures: {floor_z_m: 0, boxes: []}\n", "/t.yaml: pois': required");
  expect_error("pois: []\nfixtures: {floor_z_m: 0, boxes: []}\n", "pois");
  expect_error("pois: [{name: a, radius_m: 0.2}]\nfixtures: {floor_z_m: 0, boxes: []}\n", "pois[0].center");
  const std::string poi = "pois: [{name: a, center: [1, 0, 1], radius_m: 0.2}]\n";
  expect_error(poi, "'" + dir + "/t.yaml: fixtures': required");
  expect_error(poi + "fixtures: {boxes: []}\n", "fixtures.floor_z_m': required");
  expect_error(poi + "fixtures: {floor_z_m: 0}\n", "fixtures.boxes': required");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: t, size: [1, 1, 1]}]}\n", "fixtures.boxes[0].center");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: t, center: [1, 1, 1]}]}\n", "fixtures.boxes[0].size");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: t, size: [1, 0, 1], center: [1, 1, 1]}]}\n",
               "fixtures.boxes[0].size': every edge must be > 0");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{size: [1, 1, 1], center: [1, 1, 1]}]}\n",
               "fixtures.boxes[0].name");
  expect_error(poi + "fixtures: {floor_z_m: .nan, boxes: []}\n", "fixtures.floor_z_m");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: t, size: [1, 1], center: [1, 1, 1]}]}\n",
               "fixtures.boxes[0].size");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: t, size: [1, 1, 1], center: [1, 1, 1], rpy: [0, 0, 1]}]}\n",
               "fixtures.boxes[0].rpy");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: t, size: [1, 1, 1], center: [1, 1, 1]},"
                     " {name: t, size: [1, 1, 1], center: [2, 1, 1]}]}\n",
               "fixtures.boxes[1].name");
  expect_error(poi + "fixtures: {floor_z_m: 0, boxes: [{name: floor, size: [1, 1, 1], center: [1, 1, 1]}]}\n",
               "fixtures.boxes[0].name");
  expect_error(poi + "fixtures: [1, 2]\n", "fixtures");
  const TaskSpec ok = [&] {
    std::ofstream(dir + "/ok.yaml") << cell;
    return LoadTask(dir + "/ok.yaml");
  }();
  EXPECT_EQ(ok.task_id, "ok");
  EXPECT_EQ(ok.scene, "") << "a real cell has no simulated scene";
  ASSERT_EQ(ok.pois.size(), 1u);
  EXPECT_EQ(ok.pois[0].name, "objects");
  EXPECT_EQ(ok.Method(), ScoringMethod::kSrp);
  // The collision checker's boxes: the task's, then the floor as a slab whose top is floor_z_m.
  const auto boxes = FixtureBoxes(ok.fixtures);
  ASSERT_EQ(boxes.size(), 3u);
  EXPECT_EQ(boxes[0].name, "table");
  EXPECT_TRUE(boxes[0].X_WB.translation().isApprox(Eigen::Vector3d(0.85, 0.0, 0.375)));
  EXPECT_TRUE(boxes[0].size.isApprox(Eigen::Vector3d(0.5, 0.8, 0.75)));
  EXPECT_TRUE(boxes[0].X_WB.linear().isIdentity(1e-12));
  EXPECT_EQ(boxes[1].name, "shelf");
  // Yaw 90 degrees: the shelf's x edge lies along W's y.
  EXPECT_LT((boxes[1].X_WB.linear() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  EXPECT_EQ(boxes[2].name, "floor");
  EXPECT_NEAR(boxes[2].X_WB.translation().z() + boxes[2].size.z() / 2, -0.01, 1e-12);
  EXPECT_GE(boxes[2].size.x(), 10.0);
  expect_error(cell + "seed: -1\n", "seed");
  const TaskSpec random = [&] {
    std::ofstream(dir + "/random.yaml") << cell + "method: random\nseed: 3\n";
    return LoadTask(dir + "/random.yaml");
  }();
  EXPECT_FALSE(random.Scored());
  EXPECT_EQ(random.seed, 3);
  EXPECT_EQ(random.MinGain(), 0);
  std::ofstream(dir + "/oracle.yaml") << cell + "method: oracle\nmin_gain_points: 5\n";
  const TaskSpec oracle = LoadTask(dir + "/oracle.yaml");
  EXPECT_EQ(oracle.Method(), ScoringMethod::kOracle);
  EXPECT_EQ(oracle.MinGain(), 5);
}

// At 10 % datagram loss about one OBSERVE/TSDF_ACK exchange in five loses
// its request or its reply. frontel-tsdf ignores a repeat of an OBSERVE in
// progress and answers a finished one from its reply cache, so the repeat
// is what recovers a loss: the shipped re-send period must be short next to
// how long the tsdf itself may take (observe_timeout_s, after which it
// answers FAILED), and the whole wait must outlast that. With a 30 s period
// (before) every lost datagram stalled the task for 30 s and chaos_bus_test
// ran into its time limit.
TEST(ExecutiveParams, TheShippedRetryPeriodsRecoverALostDatagramBeforeTheTsdfWouldGiveUp) {
  const std::string file = frontel::test::SourceDir() + "/config/system.yaml";
  const auto params = SystemConfig::LoadFile(file).ServiceParams<ExecutiveParams>("frontel-executive");
  const double tsdf_deadline_s = YAML::LoadFile(file)["services"]["frontel-tsdf"]["observe_timeout_s"].as<double>();
  ASSERT_GT(tsdf_deadline_s, 0);
  for (const auto& [name, policy] : {std::pair<const char*, RetryPolicy>{"observe", params.observe},
                                     std::pair<const char*, RetryPolicy>{"poi_init", params.poi_init}}) {
    SCOPED_TRACE(name);
    EXPECT_LE(policy.timeout_s, tsdf_deadline_s / 4) << "a lost request or reply waits out the period";
    EXPECT_GE(policy.timeout_s * policy.max_attempts, 2 * tsdf_deadline_s)
        << "the executive would give up while the tsdf can still answer";
  }
  // The arm answers a repeated trajectory id with its status: more than two
  // sends, so that losing a trajectory and one re-send does not fail the view.
  EXPECT_GE(params.trajectory.max_attempts, 4);
}

}  // namespace
}  // namespace frontel::executive
