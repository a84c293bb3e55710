// The bus guard over every LCM type: the first byte picks the type from the
// lists the wire-check generator writes (frontel/wire_types.hpp,
// procman_lcm/wire_types.hpp: a type added to lcmtypes/ is in them with no
// hand work), the rest is the message as it would arrive. It goes the way
// of every subscription, Bus::Decode (the generated WireCheck, then LCM's
// decode), then the validator the receivers run on that type, if it has one
// (joint_trajectory_t: frontel-sim's ArmDriver::Validate on the repository's
// robot; score_request_t's checks are the scorer service's own, not reached
// here without linking that service).
// Properties: a message the guard accepts re-encodes to the same bytes; the
// validators refuse with std::invalid_argument only.

#include <cmath>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "frontel/bus/bus.h"
#include "frontel/bus/chunking.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/system_config.h"
#include "frontel/map_model/map_store.h"
#include "frontel/robot/robot_model.h"
#include "frontel/sim/arm_driver.h"
#include "frontel/wire_types.hpp"
#include "fuzz/fuzz_support.h"
#include "procman_lcm/wire_types.hpp"

namespace frontel::fuzz {
namespace {

using AllTypes = decltype(std::tuple_cat(std::declval<wire::frontel_types>(), std::declval<wire::procman_lcm_types>()));
constexpr size_t kTypes = std::tuple_size_v<AllTypes>;
static_assert(kTypes < 256, "one byte picks the type");

// What the receivers of each type check after decoding (no-op for the rest).
template <class Msg>
void Validate(const Msg&) {}
void Validate(const depth_image_t& m) { (void)DecodeDepth(m); }
void Validate(const depth_frame_t& m) {
  ValidateDepthFrame(m);
  (void)DecodeDepth(m.image);
}
void Validate(const pose_t& m) { (void)PoseFromLcm(m); }
void Validate(const camera_intrinsics_t& m) { (void)CameraFromLcm(m); }
void Validate(const map_delta_t& m) { (void)map::DecodeDelta({m}); }
void Validate(const map_block_t& m) { (void)map::DecodeBlock(m); }
void Validate(const map_region_t& m) { (void)map::DecodeRegion(m); }
// The arm's check of a trajectory (frontel-sim's ArmDriver, on the
// repository's robot: joint names, knot times, limits, start, rest).
const sim::ArmDriver& TheArm() {
  static const robot::RobotModel robot = [] {
    const auto system = SystemConfig::LoadFile(SourcePath("config/system.yaml"));
    const auto params = system.RobotParams<robot::RobotParams>();
    return robot::RobotModel::FromUrdfFile(system.ResolvePath(params.urdf), params.base_link, params.flange_link);
  }();
  static const sim::ArmDriver arm(robot, sim::ArmDriverParams{});
  return arm;
}
void Validate(const joint_trajectory_t& m) { (void)TheArm().Validate(TrajectoryFromLcm(m)); }
void Validate(const chunk_t& m) {
  // One chunk on its own (a fresh reassembler): a whole payload or nothing.
  Reassembler r;
  const auto payload = r.Add(m, 0.0);
  if (payload && static_cast<int64_t>(payload->bytes.size()) != m.payload_size) {
    Fail("a single chunk reassembled to " + std::to_string(payload->bytes.size()) + " bytes, it claims " +
         std::to_string(m.payload_size));
  }
}


Bus& TheBus() {
  static Bus bus("memq://");
  return bus;
}

template <class Msg>
void DecodeOne(const uint8_t* data, size_t size) {
  Msg msg{};
  if (!TheBus().Decode(data, size, "FUZZ", msg)) return;
  const std::vector<uint8_t> again = EncodeLcm(msg);
  if (again.size() != size || !std::equal(again.begin(), again.end(), data)) {
    Fail(std::string(Msg::getTypeName()) + ": the guard accepted " + std::to_string(size) +
         " bytes that re-encode to " + std::to_string(again.size()) + " other bytes");
  }
  try {
    Validate(msg);
  } catch (const std::invalid_argument&) {
    // refused with a reason: what a bad message must get
  }
}

template <size_t... I>
void Dispatch(size_t type, const uint8_t* data, size_t size, std::index_sequence<I...>) {
  ((type == I ? DecodeOne<std::tuple_element_t<I, AllTypes>>(data, size) : void()), ...);
}

template <size_t... I>
void AddSamples(std::vector<Seed>& seeds, std::index_sequence<I...>) {
  auto add = [&](size_t index, auto tag) {
    using Msg = typename decltype(tag)::type;
    for (int64_t n : {0, 1, 3}) {
      seeds.push_back({std::string(Msg::getTypeName()) + "-" + std::to_string(n),
                       Concat({static_cast<uint8_t>(index)}, wire::EncodeSample<Msg>(n))});
    }
  };
  (add(I, std::type_identity<std::tuple_element_t<I, AllTypes>>{}), ...);
}

template <class Msg>
size_t IndexOf() {
  size_t index = kTypes;
  [&]<size_t... I>(std::index_sequence<I...>) {
    ((std::is_same_v<Msg, std::tuple_element_t<I, AllTypes>> ? (index = I, 0) : 0), ...);
  }(std::make_index_sequence<kTypes>{});
  return index;
}

template <class Msg>
Seed Real(const std::string& name, const Msg& msg) {
  return {name, Concat({static_cast<uint8_t>(IndexOf<Msg>())}, EncodeLcm(msg))};
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  std::vector<Seed> seeds;
  AddSamples(seeds, std::make_index_sequence<kTypes>{});
  // Real messages with meaningful values.
  PinholeCamera camera;
  camera.width = 8;
  camera.height = 6;
  camera.fx = camera.fy = 10;
  camera.cx = 3.5;
  camera.cy = 2.5;
  cv::Mat depth(6, 8, CV_16UC1);
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 8; ++u) depth.at<uint16_t>(v, u) = static_cast<uint16_t>(500 + 37 * u + 101 * v);
  seeds.push_back(Real("depth-raw", EncodeDepth(depth, camera, depth_image_t::ENCODING_RAW_U16)));
  seeds.push_back(Real("depth-png", EncodeDepth(depth, camera, depth_image_t::ENCODING_PNG16)));
  depth_frame_t frame;
  frame.image = EncodeDepth(depth, camera, depth_image_t::ENCODING_PNG16);
  frame.X_WC = PoseToLcm(Isometry3::Identity());
  frame.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
  seeds.push_back(Real("frame", frame));
  map::MapDelta delta;
  delta.source = "tsdf";
  delta.delta_id = 7;
  for (int i = 0; i < 5; ++i) {
    map::Element e;
    e.position_W = Eigen::Vector3f(0.1f * i, 0.05f, 0.3f);
    e.radius_m = 0.005f;
    (i % 2 ? delta.frontels : delta.surfels).push_back(e);
  }
  for (int8_t layout : {map_block_t::LAYOUT_FLOAT32, map_block_t::LAYOUT_COMPACT16}) {
    const auto chunks = map::EncodeDelta(delta, 0.25, layout, 1 << 16, 1);
    seeds.push_back(Real("delta-" + std::to_string(layout), chunks.at(0)));
  }
  // A trajectory the arm accepts: from its initial position, a small move and back to rest.
  JointTrajectory trajectory{11, TheArm().robot().joint_names(), {}};
  const Eigen::VectorXd q0 = TheArm().position();
  for (int k = 0; k <= 10; ++k) {
    const double s = k / 10.0;
    Eigen::VectorXd q = q0;
    q[0] += 0.05 * (0.5 - 0.5 * std::cos(M_PI * s));
    Eigen::VectorXd qd = Eigen::VectorXd::Zero(q0.size());
    qd[0] = 0.05 * 0.5 * M_PI * std::sin(M_PI * s);
    trajectory.points.push_back({s, q, qd});
  }
  if (!TheArm().Validate(trajectory).empty()) Fail("the seed trajectory is refused: " + TheArm().Validate(trajectory));
  seeds.push_back(Real("trajectory", TrajectoryToLcm(trajectory)));
  const auto chunks = SplitPayload(EncodeLcm(frame), depth_frame_t::getHash(), "sensor", 1, 1 << 16, 1);
  seeds.push_back(Real("chunk", chunks.at(0)));
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel::fuzz;
  if (size < 1 || data[0] >= kTypes) return 0;
  Dispatch(data[0], data + 1, size - 1, std::make_index_sequence<kTypes>{});
  return 0;
}
