// The NBV policy (frontel/executive/nbv_loop.h) against in-process fakes of
// its ports, with no bus: candidates tried in decreasing gain until one is
// feasible, the volume re-centred where the chosen view was scored, the two
// stop rules, the random baseline's order without scoring, the reachability
// pre-filter, progress saved and resumed after an abort, and a failing
// observation ending the task with the report written before the final
// status. With stations (a mobile base): visited in order, each with its own
// initial scan, POI_INIT of the POIs it serves (listed or reachable) and its
// own stop rule, the views planned on its base.

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "frontel/common/view_sampling.h"
#include "frontel/executive/candidate_order.h"
#include "frontel/executive/ik.h"
#include "frontel/executive/nbv_loop.h"
#include "support/robot_fixture.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

const VolumeGrid kGrid{128, 0.0117, 8};

/// Every port of the loop, in process, recording what it is asked.
class FakeWorld final : public ScorePort, public PlanPort, public ArmPort, public ObservePort, public StatusPort {
 public:
  explicit FakeWorld(int joints) : q(Eigen::VectorXd::Zero(joints)) {}

  // --- score: gain of view i = (i + 1) / 1000 / scoring number, unless `gains` is set.
  std::function<std::vector<float>(const ScoreQuery&)> gains;
  std::function<void(int scoring)> before_scoring;  // may throw
  std::vector<ScoreQuery> scorings;
  std::vector<Candidate> scored;  // the views of the latest scoring
  std::vector<std::set<std::string>> scored_pois;  // the POIs of each scoring's views

  Scores Score(const ScoreQuery& query) override {
    scorings.push_back(query);
    if (before_scoring) before_scoring(static_cast<int>(scorings.size()));
    scored = *query.views;
    scored_pois.emplace_back();
    for (const auto& c : scored) scored_pois.back().insert(c.poi_name);
    Scores s;
    if (gains) {
      s.gains = gains(query);
    } else {
      for (size_t i = 0; i < scored.size(); ++i) s.gains.push_back((i + 1) / 1000.0f / scorings.size());
    }
    s.phase_s["score"] = 0.5;
    return s;
  }

  /// Index of a pose among the latest scoring's views (-1: none).
  int IndexOf(const Eigen::Isometry3d& X_WC) const {
    for (size_t i = 0; i < scored.size(); ++i) {
      if (scored[i].view.X_WC.isApprox(X_WC, 1e-12)) return static_cast<int>(i);
    }
    return -1;
  }

  // --- plan: feasible unless `refuse` names a failure.
  std::function<std::string(const Eigen::Isometry3d&)> refuse;
  std::function<bool(const Eigen::Isometry3d&)> reachable;
  std::vector<Eigen::Isometry3d> planned;
  int collision_maps_used = 0;
  std::vector<Eigen::VectorXd> arm_was_at;

  Eigen::Isometry3d plan_base = Eigen::Isometry3d::Identity();  // as SetBasePose left it
  std::vector<Eigen::Isometry3d> planned_bases;                // plan_base at each PlanTo

  MotionAttempt PlanTo(const Eigen::VectorXd& q0, const Eigen::Isometry3d& X_WC) override {
    planned.push_back(X_WC);
    planned_bases.push_back(plan_base);
    MotionAttempt a;
    a.ik_s = 0.001;
    a.failure = refuse ? refuse(X_WC) : "";
    if (a.failure.empty()) {
      Eigen::VectorXd goal = q0;
      goal[0] += 0.1;
      a.path = {q0, goal};
      a.planning_s = 0.01;
    }
    return a;
  }
  bool Reachable(const Eigen::Isometry3d& X_WC, const Eigen::VectorXd&) override {
    return !reachable || reachable(X_WC);
  }
  int joint_plans = 0;
  bool refuse_joint_plans = false;  // then the loop retraces the way it came
  MotionAttempt PlanToJoints(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) override {
    ++joint_plans;
    MotionAttempt a;
    if (refuse_joint_plans) {
      a.failure = "path failed the dense re-check";
    } else {
      a.path = {q0, goal};
    }
    return a;
  }
  std::string StraightMoveBlocked(const Eigen::VectorXd&, const Eigen::VectorXd&) override { return ""; }
  int collision_maps_dropped = 0;
  size_t UseCollisionMap(std::shared_ptr<octomap::OcTree> tree) override {
    ++(tree ? collision_maps_used : collision_maps_dropped);
    return 0;
  }
  void ArmWasAt(const Eigen::VectorXd& at) override { arm_was_at.push_back(at); }
  void SetBasePose(const Eigen::Isometry3d& X_WB) override { plan_base = X_WB; }

  // --- arm: executes every trajectory at once.
  Eigen::VectorXd q;
  int64_t now = 1000;
  std::vector<JointTrajectory> trajectories;

  ArmReading Read() override { return ArmReading{q, now += 1000}; }
  std::string Execute(const JointTrajectory& t, double* seconds) override {
    trajectories.push_back(t);
    q = t.points.back().positions;
    *seconds = t.Duration();
    return "";
  }
  int Contacts() const override { return 0; }
  // --- the base: moves at once.
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Isometry3d> base_moves;
  std::vector<Eigen::VectorXd> q_at_base_move;
  std::string MoveBase(const Eigen::Isometry3d& X_WB, double* seconds) override {
    base_moves.push_back(X_WB);
    q_at_base_move.push_back(q);
    base = X_WB;
    *seconds = 1;
    return "";
  }

  // --- observe: each OBSERVE clears 100 unknown voxels and makes a map version.
  std::vector<ObserveQuery> observes;
  int poi_inits = 0;
  int fail_observe = -1;  // the observation (1-based) answered failed
  int64_t unknown = 1000, map_version = 0;

  std::vector<std::vector<std::string>> poi_init_names;  // the POIs of each POI_INIT
  std::vector<Eigen::Isometry3d> observe_bases;          // the base at each OBSERVE

  VolumeGrid AnnouncedGrid() override { return kGrid; }
  ObserveAck InitPois(int64_t request_id, const std::vector<Poi>& pois) override {
    ++poi_inits;
    poi_init_names.emplace_back();
    for (const auto& p : pois) poi_init_names.back().push_back(p.name);
    return ObserveAck{true, "", request_id, 0, unknown, ++map_version};
  }
  ObserveAck Observe(const ObserveQuery& query) override {
    observes.push_back(query);
    observe_bases.push_back(base);
    if (static_cast<int>(observes.size()) == fail_observe) {
      return ObserveAck{false, "only 1 of 3 frames at rest", query.request_id, 1, -1, 0};
    }
    unknown -= 100;
    return ObserveAck{true, "", query.request_id, query.num_frames, unknown, ++map_version};
  }
  MapVersion WaitMapVersion(int64_t delta_id) override { return MapVersion{delta_id, 10 * delta_id, 20 * delta_id}; }
  std::shared_ptr<octomap::OcTree> CollisionMap(int64_t) override { return std::make_shared<octomap::OcTree>(0.05); }

  // --- status
  std::vector<StatusView> shown;  // published at once
  int announced = 0;
  void Show(const StatusView& status, bool publish_now) override {
    if (publish_now) shown.push_back(status);
  }
  size_t announced_views = 0;
  void AnnounceCandidates(const std::vector<Candidate>& c) override {
    ++announced;
    announced_views = c.size();
  }
  void WaitWhilePaused() override {}

  NbvPorts Ports() { return NbvPorts{*this, *this, *this, *this, *this}; }
};

class NbvLoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir() + "/nbv_loop_test/" + testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    settings_.state_dir = dir_ + "/state";
    settings_.report_dir = dir_ + "/reports";
    task_.task_id = "fake";
    task_.pois = {Poi{"cup", Eigen::Vector3d(1.0, 0.2, 0.9), 0.1}};
    task_.views.num_latitudes = 2;
    task_.views.num_longitudes = 3;
    task_.views.num_rolls = 2;  // 12 views
    task_.max_iterations = 3;
  }

  robot::RobotModel robot_ = test::RepositoryRobot();
  std::string dir_;
  NbvLoopSettings settings_;
  TaskSpec task_;
};

TEST_F(NbvLoopTest, TriesCandidatesInDecreasingGainAndObservesInTheVolumeTheChosenViewWasScoredIn) {
  FakeWorld world(robot_.num_joints());
  world.refuse = [&](const Eigen::Isometry3d& X) {
    return world.IndexOf(X) == 11 ? std::string("no exact path found in 1 s") : std::string();
  };
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  size_t shown_at_end = 0;
  loop.on_end = [&](const TaskProgress& p) {
    EXPECT_TRUE(p.finished);
    shown_at_end = world.shown.size();
  };
  const TaskProgress progress = loop.Run(false);

  ASSERT_EQ(progress.iterations.size(), 3u);
  EXPECT_EQ(progress.stop_reason, "reached 3 views");
  EXPECT_EQ(world.poi_inits, 1);
  ASSERT_EQ(world.scorings.size(), 3u);
  const Eigen::Vector3d center = kGrid.SnappedCenter(task_.pois[0].center_W);
  for (size_t k = 0; k < 3; ++k) {
    const IterationRecord& r = progress.iterations[k];
    EXPECT_EQ(r.chosen_view, 10) << "the best view (11) has no path: the next best is taken";
    EXPECT_EQ(r.attempts, 2);
    EXPECT_EQ(r.failures.at("no path"), 1);
    EXPECT_FLOAT_EQ(r.best_gain, 12 / 1000.0f / (k + 1));
    EXPECT_FLOAT_EQ(r.chosen_gain, 11 / 1000.0f / (k + 1));
    EXPECT_EQ(r.chosen_poi, "cup");
    // Scored on the map version of the previous observation, observed in the volume it was scored in.
    EXPECT_EQ(world.scorings[k].min_map_version, static_cast<int64_t>(k + 2));
    EXPECT_DOUBLE_EQ(world.scorings[k].volume_edge_m, kGrid.PredictedEdge());
    ASSERT_TRUE(world.observes[k + 1].volume_center_W.has_value());
    EXPECT_TRUE(world.observes[k + 1].volume_center_W->isApprox(center));
    EXPECT_EQ(r.unknown_voxels, 1000 - 100 * static_cast<int64_t>(k + 2));
    EXPECT_EQ(r.map_version, static_cast<int64_t>(k + 3));
    EXPECT_EQ(r.surfels, 10 * r.map_version);
  }
  EXPECT_FALSE(world.observes[0].volume_center_W.has_value()) << "the first view where the arm stands";
  EXPECT_EQ(world.trajectories.size(), 3u);
  EXPECT_EQ(world.collision_maps_used, 4) << "the first view's and one per view";
  // Status: the view being moved to is shown, the report is written before the final state.
  bool moving_with_target = false;
  for (const auto& s : world.shown) {
    moving_with_target |= s.state == LoopState::kMoving && s.target && s.target->index == 10;
  }
  EXPECT_TRUE(moving_with_target);
  ASSERT_FALSE(world.shown.empty());
  EXPECT_EQ(world.shown.back().state, LoopState::kDone);
  EXPECT_EQ(shown_at_end, world.shown.size() - 1);
  EXPECT_TRUE(LoadProgress(loop.progress_file()).finished);
}

TEST_F(NbvLoopTest, StopsWhenTheBestGainFallsBelowTheThreshold) {
  FakeWorld world(robot_.num_joints());
  world.gains = [&](const ScoreQuery& q) {
    const float scale = world.scorings.size() == 1 ? 1.0f : 0.01f;  // the second scoring finds little
    return std::vector<float>(q.views->size(), 0.01f * scale);
  };
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(false);
  EXPECT_EQ(progress.iterations.size(), 1u);
  EXPECT_TRUE(progress.finished);
  EXPECT_EQ(progress.stop_reason.rfind("best gain 0.0001", 0), 0u) << progress.stop_reason;
}

TEST_F(NbvLoopTest, StopsWhenEveryFeasibleViewGainsLessThanTheThreshold) {
  FakeWorld world(robot_.num_joints());
  // View 0 gains less than min_gain_m2 (0.002); every other view is infeasible.
  world.refuse = [&](const Eigen::Isometry3d& X) {
    return world.IndexOf(X) >= 1 ? std::string("no IK solution") : std::string();
  };
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(false);
  EXPECT_TRUE(progress.iterations.empty());
  EXPECT_EQ(progress.stop_reason.rfind("the best feasible view gains less than", 0), 0u) << progress.stop_reason;
  EXPECT_NE(progress.stop_reason.find("no IK solution x11"), std::string::npos) << progress.stop_reason;
  EXPECT_TRUE(world.trajectories.empty());
}

TEST_F(NbvLoopTest, TheRandomBaselineTakesItsSeededOrderWithoutScoring) {
  task_.method = "random";
  task_.seed = 7;
  FakeWorld world(robot_.num_joints());
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(false);
  EXPECT_TRUE(world.scorings.empty());
  ASSERT_EQ(progress.iterations.size(), 3u);
  std::set<size_t> taken;
  for (const auto& r : progress.iterations) {
    const auto order = RandomOrder(12, 7, r.iteration, taken);
    EXPECT_EQ(r.chosen_view, static_cast<int>(order.front()));
    EXPECT_EQ(r.attempts, 1);
    taken.insert(static_cast<size_t>(r.chosen_view));
  }
  EXPECT_EQ(world.announced, 3) << "CANDIDATE_VIEWS before each choice";
}

TEST_F(NbvLoopTest, ThePrefilterScoresOnlyViewpointsWithAReachableRoll) {
  task_.prefilter_reachable = true;
  FakeWorld world(robot_.num_joints());
  const auto views = SampleViewSphere(task_.pois[0].center_W, 0, task_.views);  // 6 viewpoints x 2 rolls
  world.reachable = [&](const Eigen::Isometry3d& X) {
    for (size_t i = 0; i < views.size(); ++i) {
      if (views[i].X_WC.isApprox(X, 1e-12)) return i == 0 || i == 7;  // viewpoint 0 roll 0, viewpoint 3 roll 1
    }
    return false;
  };
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  loop.Run(false);
  ASSERT_FALSE(world.scorings.empty());
  ASSERT_EQ(world.scorings[0].views->size(), 4u) << "both rolls of viewpoints 0 and 3";
  EXPECT_EQ(world.announced_views, 12u) << "CANDIDATE_VIEWS: the whole sphere, for frontel-eval";
  std::set<std::pair<int, int>> viewpoints;
  for (const auto& c : *world.scorings[0].views) viewpoints.insert({c.view.latitude_index, c.view.longitude_index});
  EXPECT_EQ(viewpoints, (std::set<std::pair<int, int>>{{views[0].latitude_index, views[0].longitude_index},
                                                       {views[7].latitude_index, views[7].longitude_index}}));
}

/// The real closed-form IK as the plan port, without collision checking: a
/// view is feasible exactly when IK reaches it (deterministic, unlike RRT).
class IkOnlyPlan final : public PlanPort {
 public:
  IkOnlyPlan(const robot::RobotModel& robot, const Eigen::Isometry3d& X_FC) : ik_(robot, X_FC, IkParams{}) {}
  MotionAttempt PlanTo(const Eigen::VectorXd& q0, const Eigen::Isometry3d& X_WC) override {
    MotionAttempt a;
    const auto solutions = ik_.Solve(X_WC, q0);
    if (solutions.empty()) {
      a.failure = "no IK solution";
    } else {
      a.path = {q0, solutions.front()};
    }
    return a;
  }
  bool Reachable(const Eigen::Isometry3d& X_WC, const Eigen::VectorXd& q0) override {
    return !ik_.Solve(X_WC, q0).empty();
  }
  MotionAttempt PlanToJoints(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) override {
    MotionAttempt a;
    a.path = {q0, goal};
    return a;
  }
  std::string StraightMoveBlocked(const Eigen::VectorXd&, const Eigen::VectorXd&) override { return ""; }
  size_t UseCollisionMap(std::shared_ptr<octomap::OcTree>) override { return 0; }
  void ArmWasAt(const Eigen::VectorXd&) override {}
  void SetBasePose(const Eigen::Isometry3d&) override {}
  bool analytic() const { return ik_.analytic(); }

 private:
  InverseKinematics ik_;
};

TEST_F(NbvLoopTest, WithTheRealIkThePrefilterChoosesTheSameViewsAsScoringAll) {
  // The shipped scenario's task (3 POIs, 2880 views), the repository arm.
  TaskSpec task = LoadTask(test::SourceDir() + "/config/tasks/scenario1.yaml");
  task.initial_scan_rad.clear();
  task.start_positions_rad.clear();
  task.max_iterations = 4;
  const Eigen::Isometry3d X_FC = test::RepositoryRobotParams().HandEye();
  auto run = [&](bool prefilter, std::vector<std::vector<double>>* chosen, size_t* scored) {
    task.prefilter_reachable = prefilter;
    FakeWorld world(robot_.num_joints());
    world.q = Eigen::Map<const Eigen::VectorXd>(
        std::vector<double>{0.0, -0.3, -0.3, 0.0, 1.64, 0.0}.data(), robot_.num_joints());
    // A gain per camera pose that does not depend on the other views scored.
    world.gains = [](const ScoreQuery& q) {
      std::vector<float> g;
      for (const auto& c : *q.views) {
        const Eigen::Vector3d p = c.view.X_WC.translation(), z = c.view.X_WC.linear().col(2);
        g.push_back(static_cast<float>(0.01 + 0.005 * (1 + std::sin(37 * p.x() + 11 * p.y() + 5 * z.z()))));
      }
      return g;
    };
    IkOnlyPlan plan(robot_, X_FC);
    EXPECT_TRUE(plan.analytic());
    NbvLoopSettings settings = settings_;
    settings.state_dir += prefilter ? "/on" : "/off";
    NbvLoop loop(task, robot_, settings,
                 NbvPorts{world, plan, world, world, world});
    const TaskProgress progress = loop.Run(false);
    for (const auto& r : progress.iterations) chosen->push_back(r.X_WC);
    *scored = world.scorings.front().views->size();
  };
  std::vector<std::vector<double>> all, filtered;
  size_t scored_all = 0, scored_filtered = 0;
  run(false, &all, &scored_all);
  run(true, &filtered, &scored_filtered);
  ASSERT_EQ(all.size(), 4u);
  EXPECT_EQ(filtered, all) << "the same camera pose at every view";
  EXPECT_EQ(scored_all, 2880u);
  EXPECT_LT(scored_filtered, scored_all * 3 / 4) << scored_filtered << " of " << scored_all << " views scored";
}

TEST_F(NbvLoopTest, AnAbortedTaskIsSavedAndANewLoopResumesAfterItsLastView) {
  TaskProgress aborted;
  {
    FakeWorld world(robot_.num_joints());
    world.before_scoring = [](int scoring) {
      if (scoring == 2) throw TaskAborted("aborted while waiting for SCORE_RESULT");
    };
    NbvLoop loop(task_, robot_, settings_, world.Ports());
    EXPECT_THROW(loop.Run(false), TaskAborted);
    aborted = LoadProgress(loop.progress_file());
    EXPECT_EQ(world.shown.back().state, LoopState::kFailed);
  }
  EXPECT_FALSE(aborted.finished);
  ASSERT_EQ(aborted.iterations.size(), 1u);
  EXPECT_EQ(aborted.stop_reason, "aborted while waiting for SCORE_RESULT");

  FakeWorld world(robot_.num_joints());
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(true);
  EXPECT_EQ(world.poi_inits, 0) << "initialised before the abort";
  EXPECT_EQ(progress.restarts, 1);
  EXPECT_EQ(progress.run_folder, aborted.run_folder);
  ASSERT_EQ(progress.iterations.size(), 3u);
  EXPECT_EQ(progress.iterations[0].chosen_view, aborted.iterations[0].chosen_view);
  ASSERT_FALSE(world.arm_was_at.empty());
  EXPECT_TRUE(world.arm_was_at[0].isApprox(Eigen::Map<const Eigen::VectorXd>(
      aborted.iterations[0].q.data(), static_cast<Eigen::Index>(aborted.iterations[0].q.size()))))
      << "where the arm stood at the saved view is free";
  ASSERT_FALSE(world.observes.empty());
  EXPECT_FALSE(world.observes[0].volume_center_W.has_value()) << "resuming observes from where the arm stands";
  EXPECT_EQ(world.scorings.size(), 2u);
}

Eigen::Isometry3d BaseAt(double x, double y, double yaw_deg) {
  TaskStation s;
  s.base_xyz = Eigen::Vector3d(x, y, 0);
  s.base_rpy_deg = Eigen::Vector3d(0, 0, yaw_deg);
  return s.X_WB();
}

TEST_F(NbvLoopTest, StationsAreVisitedInOrderEachWithItsScanPoisAndStopRule) {
  // Four POIs: a near station s1, b near s2, c listed by s3, d reachable from none.
  task_.pois = {Poi{"a", Eigen::Vector3d(1.0, 0.0, 0.9), 0.1}, Poi{"b", Eigen::Vector3d(4.0, 1.0, 0.9), 0.1},
                Poi{"c", Eigen::Vector3d(4.0, 4.0, 0.9), 0.1}, Poi{"d", Eigen::Vector3d(20.0, 20.0, 0.9), 0.1}};
  task_.max_iterations = 5;
  task_.min_reachable_viewpoints = 6;  // every viewpoint of the 6
  task_.initial_scan_rad = {{0.1, -0.3, -0.9, 0.0, 1.5, 0.0}};
  task_.travel_rad = {0.0, -0.5, -0.5, 0.0, 1.0, 0.0};
  TaskStation s1, s2, s3;
  s1.name = "s1";
  s1.max_views = 2;
  s2.name = "s2";
  s2.base_xyz = Eigen::Vector3d(4.0, 0.0, 0.0);
  s2.base_rpy_deg = Eigen::Vector3d(0, 0, 90);
  s2.initial_scan_rad = {{0.2, -0.3, -0.9, 0.0, 1.5, 0.0}, {0.3, -0.3, -0.9, 0.0, 1.5, 0.0}};
  s3.name = "s3";
  s3.base_xyz = Eigen::Vector3d(4.0, 3.0, 0.0);
  s3.pois = {"c"};
  task_.stations = {s1, s2, s3};
  const std::vector<Eigen::Isometry3d> bases = {BaseAt(0, 0, 0), BaseAt(4, 0, 90), BaseAt(4, 3, 0)};

  FakeWorld world(robot_.num_joints());
  // Reachable: camera within 2.5 m of the base the plan port stands on.
  world.reachable = [&](const Eigen::Isometry3d& X_WC) {
    return (X_WC.translation() - world.plan_base.translation()).head<2>().norm() < 2.5;
  };
  // s1 and s3 find plenty; s2's second scoring finds little (its stop rule).
  std::map<int, int> scorings_at;  // by station
  world.gains = [&](const ScoreQuery& q) {
    int at = -1;
    for (size_t k = 0; k < bases.size(); ++k) at = world.base.isApprox(bases[k], 1e-12) ? static_cast<int>(k) : at;
    const int n = ++scorings_at[at];
    const float g = at == 1 && n == 2 ? 0.0001f : 0.01f;
    std::vector<float> gains;
    for (size_t i = 0; i < q.views->size(); ++i) gains.push_back(g * (1 + 0.001f * i));
    return gains;
  };
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(false);

  // The base went to each station in order, the arm at travel_rad each time.
  ASSERT_EQ(world.base_moves.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_TRUE(world.base_moves[k].isApprox(bases[k], 1e-12)) << "station " << k;
    EXPECT_LT((world.q_at_base_move[k] - Eigen::Map<const Eigen::VectorXd>(task_.travel_rad.data(), 6))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
  }
  // One POI_INIT per station, of the POIs it serves.
  EXPECT_EQ(world.poi_init_names, (std::vector<std::vector<std::string>>{{"a"}, {"b"}, {"c"}}));
  // Each station's scan (s2 its own two poses, the others the task's one)
  // then its first view, all observed on that station's base.
  // OBSERVEs: s1: scan 1 + first 1 + 2 views; s2: scan 2 + first 1 + 1 view; s3: scan 1 + first 1 + 2 views.
  const std::vector<int> station_of_observe = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2};
  ASSERT_EQ(world.observes.size(), station_of_observe.size());
  for (size_t i = 0; i < station_of_observe.size(); ++i) {
    EXPECT_TRUE(world.observe_bases[i].isApprox(bases[static_cast<size_t>(station_of_observe[i])], 1e-12))
        << "OBSERVE " << i;
  }
  for (const size_t first_view : {1u, 6u, 9u}) {
    EXPECT_FALSE(world.observes[first_view].volume_center_W.has_value()) << "a station's first view, where it stands";
  }
  // Every scoring only of the station's POIs, every plan on the station's base.
  ASSERT_EQ(world.scorings.size(), 6u) << "2 at s1, 2 at s2 (the second stops it), 2 at s3";
  const std::vector<std::string> poi_of_scoring = {"a", "a", "b", "b", "c", "c"};
  for (size_t k = 0; k < world.scorings.size(); ++k) {
    EXPECT_EQ(world.scored_pois[k], std::set<std::string>{poi_of_scoring[k]}) << "scoring " << k;
  }
  ASSERT_EQ(world.planned.size(), 5u);
  const std::vector<int> station_of_view = {0, 0, 1, 2, 2};
  for (size_t i = 0; i < 5; ++i) {
    EXPECT_TRUE(world.planned_bases[i].isApprox(bases[static_cast<size_t>(station_of_view[i])], 1e-12));
    EXPECT_EQ(progress.iterations[i].station, station_of_view[i]);
  }
  // The stop rules: s1 its max_views, s2 the gain, s3 the task's max_iterations.
  ASSERT_EQ(progress.stations.size(), 3u);
  EXPECT_EQ(progress.stations[0].pois, std::vector<std::string>{"a"});
  EXPECT_EQ(progress.stations[1].pois, std::vector<std::string>{"b"});
  EXPECT_EQ(progress.stations[2].pois, std::vector<std::string>{"c"});
  EXPECT_EQ(progress.stations[0].views, 2);
  EXPECT_EQ(progress.stations[1].views, 1);
  EXPECT_EQ(progress.stations[2].views, 2);
  EXPECT_EQ(progress.stations[0].stop_reason, "reached 2 views at the station");
  EXPECT_EQ(progress.stations[1].stop_reason.rfind("best gain 0.0001", 0), 0u) << progress.stations[1].stop_reason;
  EXPECT_EQ(progress.stations[2].stop_reason, "reached 5 views");
  EXPECT_EQ(progress.unserved_pois, std::vector<std::string>{"d"});
  EXPECT_TRUE(progress.finished);
  EXPECT_EQ(progress.stop_reason, "reached 5 views at station s3; POIs no station served: d");
  EXPECT_EQ(world.collision_maps_dropped, 3) << "each station's scan path is the user's: fixtures and arm only";
  EXPECT_EQ(world.joint_plans, 2) << "to travel_rad from the last view of s1 and s2 planned (at W: a straight move)";
}

TEST_F(NbvLoopTest, AStationAfterTheViewLimitIsNotVisited) {
  task_.max_iterations = 2;
  TaskStation s1, s2;
  s1.name = "s1";
  s2.name = "s2";
  s2.base_xyz = Eigen::Vector3d(2, 0, 0);
  s2.pois = {"cup"};
  task_.stations = {s1, s2};
  FakeWorld world(robot_.num_joints());
  // Nothing is reachable from s1 (at W), everything from s2.
  world.reachable = [&](const Eigen::Isometry3d&) { return !world.plan_base.isApprox(Eigen::Isometry3d::Identity()); };
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(false);
  ASSERT_EQ(progress.stations.size(), 2u);
  EXPECT_TRUE(progress.stations[0].pois.empty());
  EXPECT_EQ(progress.stations[0].stop_reason.rfind("no POI to serve", 0), 0u) << progress.stations[0].stop_reason;
  EXPECT_EQ(world.poi_init_names, (std::vector<std::vector<std::string>>{{"cup"}})) << "no POI_INIT at s1";
  EXPECT_EQ(progress.stations[1].views, 2);
  EXPECT_EQ(world.base_moves.size(), 2u);
  EXPECT_EQ(progress.stop_reason, "reached 2 views at station s2");
}

TEST_F(NbvLoopTest, WithoutAPathToTravelRadTheArmRetracesItsWayBackFromTheStation) {
  task_.max_iterations = 3;
  task_.initial_scan_rad = {{0.1, -0.3, -0.9, 0.0, 1.5, 0.0}, {0.3, -0.3, -0.9, 0.0, 1.5, 0.0}};
  task_.travel_rad = {0.0, -0.5, -0.5, 0.0, 1.0, 0.0};
  TaskStation s1, s2;
  s1.name = "s1";
  s1.pois = {"cup"};
  s1.max_views = 2;
  s2.name = "s2";
  s2.base_xyz = Eigen::Vector3d(1, 0, 0);
  task_.stations = {s1, s2};
  FakeWorld world(robot_.num_joints());
  world.refuse_joint_plans = true;
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  const TaskProgress progress = loop.Run(false);
  EXPECT_EQ(world.joint_plans, 3) << "RRT-Connect tried 3 times";
  ASSERT_EQ(world.base_moves.size(), 2u);
  const Eigen::VectorXd travel = Eigen::Map<const Eigen::VectorXd>(task_.travel_rad.data(), 6);
  EXPECT_LT((world.q_at_base_move[1] - travel).cwiseAbs().maxCoeff(), 1e-9) << "back at travel_rad";
  // The trajectory back: every waypoint of s1's motions (2 scan moves, 2 views) in reverse order.
  std::vector<Eigen::VectorXd> forward;
  size_t back = 0;
  for (size_t i = 0; i < world.trajectories.size(); ++i) {
    if ((world.trajectories[i].points.back().positions - travel).cwiseAbs().maxCoeff() < 1e-9 && i > 0) back = i;
  }
  ASSERT_GT(back, 0u);
  EXPECT_EQ(back, 5u) << "travel at W, 2 scan moves, 2 views, then the way back";
  EXPECT_LT((world.trajectories[back].points.front().positions - world.trajectories[4].points.back().positions)
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  EXPECT_EQ(progress.stations.size(), 2u);
  EXPECT_TRUE(progress.finished) << progress.stop_reason;
}

TEST_F(NbvLoopTest, AFailedObservationFailsTheTaskAfterWritingTheReport) {
  FakeWorld world(robot_.num_joints());
  world.fail_observe = 3;  // the second view's
  NbvLoop loop(task_, robot_, settings_, world.Ports());
  bool reported = false;
  loop.on_end = [&](const TaskProgress& p) {
    reported = true;
    EXPECT_FALSE(p.finished);
  };
  try {
    loop.Run(false);
    FAIL() << "the task did not fail";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "OBSERVE failed: only 1 of 3 frames at rest");
  }
  EXPECT_TRUE(reported);
  EXPECT_EQ(loop.progress().stop_reason, "failed: OBSERVE failed: only 1 of 3 frames at rest");
  EXPECT_EQ(loop.progress().iterations.size(), 1u);
  EXPECT_EQ(world.shown.back().state, LoopState::kFailed);
  EXPECT_EQ(world.shown.back().message, "OBSERVE failed: only 1 of 3 frames at rest");
}

}  // namespace
}  // namespace frontel::executive
