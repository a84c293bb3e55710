#include "services/sim/service/sim_service.h"

#include <set>

#include "frontel/arm_status_t.hpp"
#include "frontel/arm_stop_t.hpp"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/joint_state_t.hpp"

namespace frontel::sim {
namespace {

int8_t StateToLcm(ArmState state) {
  switch (state) {
    case ArmState::kIdle: return arm_status_t::STATE_IDLE;
    case ArmState::kMoving: return arm_status_t::STATE_MOVING;
    case ArmState::kDone: return arm_status_t::STATE_DONE;
    case ArmState::kRejected: return arm_status_t::STATE_REJECTED;
    case ArmState::kStopped: return arm_status_t::STATE_STOPPED;
  }
  return arm_status_t::STATE_FAULT;
}

}  // namespace

SimService::SimService(Bus& bus, const ChannelNames& channels, const robot::RobotModel& robot,
                       const Eigen::Isometry3d& X_FC, const Scene& scene, const SimParams& params,
                       Heartbeat& heartbeat, SimDepthCamera* camera)
    : bus_(bus),
      channels_(channels),
      params_(params),
      heartbeat_(heartbeat),
      arm_(robot, params.arm),
      contact_checker_(robot, scene),
      X_FC_(X_FC),
      camera_(camera) {
  bus_.Subscribe<joint_trajectory_t>(
      channels_.arm_trajectory, [this](const joint_trajectory_t& m, const MessageInfo&) { OnTrajectory(m); });
  bus_.Subscribe<arm_stop_t>(channels_.arm_stop,
                             [this](const arm_stop_t& m, const MessageInfo&) { OnStop(m); });
  bus_.AddTimer(1.0 / params_.joint_state_rate_hz, [this] { StepArm(); });
  bus_.Subscribe<base_move_t>(channels_.base_move,
                              [this](const base_move_t& m, const MessageInfo&) { OnBaseMove(m); });
  base_state_.state = base_state_t::STATE_IDLE;
  base_since_utime_ = NowUtime();
  bus_.AddTimer(1.0 / params_.status_rate_hz, [this] {
    PublishStatus();
    PublishBaseState(NowUtime());
  });
  if (camera_ != nullptr) bus_.AddTimer(1.0 / params_.camera.rate_hz, [this] { CaptureDepth(); });
  counters_registration_ = heartbeat_.AddCounters([this](const Heartbeat::CounterSink& put) {
    put("trajectories", trajectories_);
    put("trajectories_rejected", rejected_);
    put("trajectories_repeated", repeats_);
    put("stops", stops_);
    put("contacts", contacts_);
    put("base_moves", base_moves_done_);
    put("base_moves_rejected", base_moves_rejected_);
    put("depth_frames", frames_);
  });
  const auto start = contact_checker_.Contacts(arm_.position());
  if (!start.empty()) FRONTEL_LOG(Warn) << "the arm starts in contact with the scene: " << start.front();
}

void SimService::OnTrajectory(const joint_trajectory_t& msg) {
  StepArm();  // bring the arm to now before judging where the trajectory starts
  if (known_.count(msg.trajectory_id)) {
    // A repeat (the executive re-sends when it heard no ARM_STATUS): never
    // run a trajectory twice; answer with that trajectory's status.
    ++repeats_;
    if (msg.trajectory_id == arm_.trajectory_id()) {
      PublishStatus();
    } else {
      arm_status_t again = known_[msg.trajectory_id];
      again.utime = NowUtime();
      bus_.Publish(channels_.arm_status, again);
    }
    return;
  }
  const bool was_moving = arm_.state() == ArmState::kMoving;
  std::string why;
  bool malformed = false;
  try {
    why = arm_.Start(TrajectoryFromLcm(msg), MonotonicSeconds());
  } catch (const std::invalid_argument& e) {
    why = e.what();
    malformed = true;
  }
  if (!why.empty()) {
    ++rejected_;
    FRONTEL_LOG(Warn) << "trajectory " << msg.trajectory_id << " rejected: " << why;
    if (was_moving || malformed) {
      // The running trajectory (if any) goes on; say why the new one was
      // refused without changing the arm's state.
      arm_status_t refused{};
      refused.utime = NowUtime();
      refused.trajectory_id = msg.trajectory_id;
      refused.state = arm_status_t::STATE_REJECTED;
      refused.reason = why;
      bus_.Publish(channels_.arm_status, refused);
      Remember(refused);
      return;
    }
  } else {
    ++trajectories_;
    contact_ = false;
    contact_description_.clear();
  }
  PublishStatus();
}

void SimService::Remember(const arm_status_t& status) {
  if (status.trajectory_id == 0) return;
  if (known_.insert_or_assign(status.trajectory_id, status).second)
    known_order_.push_back(status.trajectory_id);
  while (known_order_.size() > kRememberedTrajectories) {
    known_.erase(known_order_.front());
    known_order_.pop_front();
  }
}

void SimService::OnStop(const arm_stop_t& msg) {
  StepArm();
  const bool applies = msg.trajectory_id == 0 || msg.trajectory_id == arm_.trajectory_id();
  if (applies &&
      arm_.Stop(MonotonicSeconds(), "stopped by ARM_STOP " + std::to_string(msg.stop_id) +
                                        (msg.reason.empty() ? std::string() : ": " + msg.reason))) {
    ++stops_;
    FRONTEL_LOG(Warn) << "trajectory " << arm_.trajectory_id() << " " << arm_.reason();
  }
  PublishStatus();  // a stop is always answered with the arm's state
}

void SimService::OnBaseMove(const base_move_t& msg) {
  StepArm();
  if (const auto known = base_moves_.find(msg.move_id); known != base_moves_.end()) {
    // A repeat: never moved twice. The latest state of that move is its answer.
    if (msg.move_id != base_state_.move_id) {
      base_state_t again = known->second;
      again.utime = NowUtime();
      bus_.Publish(channels_.base_state, again);
    } else {
      PublishBaseState(NowUtime());
    }
    return;
  }
  std::string why;
  Eigen::Isometry3d X_WB = X_WB_;
  if (msg.move_id <= 0) {
    why = "move_id must be > 0, got " + std::to_string(msg.move_id);
  } else if (arm_.state() == ArmState::kMoving) {
    why = "the arm is moving (trajectory " + std::to_string(arm_.trajectory_id()) + ")";
  } else {
    try {
      X_WB = PoseFromLcm(msg.X_WB);
    } catch (const std::invalid_argument& e) {
      why = std::string("X_WB: ") + e.what();
    }
  }
  base_state_.move_id = msg.move_id;
  base_state_.reason = why;
  if (!why.empty()) {
    ++base_moves_rejected_;
    base_state_.state = base_state_t::STATE_REJECTED;
    FRONTEL_LOG(Warn) << "BASE_MOVE " << msg.move_id << " rejected: " << why;
  } else {
    ++base_moves_done_;
    base_state_.state = base_state_t::STATE_DONE;
    X_WB_ = X_WB;
    base_since_utime_ = NowUtime();
    contact_checker_.SetBasePose(X_WB_);
    const auto touched = contact_checker_.Contacts(arm_.position());
    if (!touched.empty()) {
      ++contacts_;
      contact_ = true;
      for (const auto& c : touched) {
        if (contact_description_.find(c) == std::string::npos) {
          contact_description_ += (contact_description_.empty() ? "" : ", ") + c;
        }
      }
      FRONTEL_LOG(Warn) << "CONTACT with the true scene where the base was placed: " << contact_description_;
    }
    const Eigen::Vector3d p = X_WB_.translation();
    FRONTEL_LOG(Info) << "BASE_MOVE " << msg.move_id << ": the base now at [" << p.x() << ", " << p.y() << ", "
                      << p.z() << "]";
  }
  PublishBaseState(NowUtime());
  base_moves_[msg.move_id] = base_state_;
  while (base_moves_.size() > kRememberedTrajectories) base_moves_.erase(base_moves_.begin());
}

void SimService::PublishBaseState(int64_t utime) {
  base_state_.utime = utime;
  base_state_.since_utime = base_since_utime_;
  base_state_.X_WB = PoseToLcm(X_WB_);
  bus_.Publish(channels_.base_state, base_state_);
}

int64_t SimService::StepArm() {
  const auto passed = arm_.Update(MonotonicSeconds());
  if (arm_.state() == ArmState::kMoving || passed.size() > 1) {
    std::set<std::string> touched;
    for (const auto& q : passed) {
      for (const auto& c : contact_checker_.Contacts(q)) touched.insert(c);
    }
    if (!touched.empty()) {
      if (!contact_) ++contacts_;
      for (const auto& c : touched) {
        if (contact_description_.find(c) == std::string::npos) {
          contact_description_ += (contact_description_.empty() ? "" : ", ") + c;
        }
      }
      if (!contact_) FRONTEL_LOG(Warn) << "CONTACT with the true scene: " << contact_description_;
      contact_ = true;
    }
  }
  const joint_state_t state =
      JointStatesToLcm(JointStates{NowUtime(), arm_.robot().joint_names(), arm_.position(), arm_.velocity()});
  bus_.Publish(channels_.joint_state, state);
  if (arm_.state() != last_state_ || arm_.trajectory_id() != last_trajectory_id_) PublishStatus();
  return state.utime;
}

void SimService::PublishStatus() {
  arm_status_t status{};
  status.utime = NowUtime();
  status.trajectory_id = arm_.trajectory_id();
  status.state = StateToLcm(arm_.state());
  status.reason = arm_.reason();
  status.contact = contact_;
  status.contact_description = contact_description_;
  bus_.Publish(channels_.arm_status, status);
  Remember(status);
  last_state_ = arm_.state();
  last_trajectory_id_ = arm_.trajectory_id();
}

void SimService::CaptureDepth() {
  // A joint state stamped at the exposure itself (a hardware-triggered
  // camera): the sensor poses the frame exactly, however long rendering takes.
  const int64_t exposure = StepArm();
  // The base as of the exposure, before the image: the sensor poses the
  // frame once it has heard where the base stood then.
  PublishBaseState(exposure);
  const Eigen::Isometry3d X_WC = X_WB_ * arm_.robot().Flange(arm_.position()) * X_FC_;
  depth_image_t image = EncodeDepth(
      camera_->CaptureMillimetres(X_WC), camera_->camera(),
      params_.depth_encoding == "png" ? depth_image_t::ENCODING_PNG16 : depth_image_t::ENCODING_RAW_U16,
      0.001f);
  image.utime = NowUtime();
  image.sensor_utime = exposure;
  image.camera_id = params_.camera_id;
  image.sequence = ++frames_;
  bus_.Publish(channels_.depth_raw, image);
}

}  // namespace frontel::sim
