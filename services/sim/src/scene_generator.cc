#include "frontel/sim/scene_generator.h"

#include <btBulletDynamicsCommon.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "frontel/sim_world/mesh_tools.h"
#include "frontel/sim_world/scene_loader.h"

namespace frontel::sim {
namespace {

btTransform ToBullet(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d R = X.linear();
  const Eigen::Vector3d p = X.translation();
  return btTransform(
      btMatrix3x3(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
      btVector3(p.x(), p.y(), p.z()));
}

Eigen::Isometry3d FromBullet(const btTransform& T) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const btMatrix3x3& R = T.getBasis();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R[r][c];
  }
  X.translation() = Eigen::Vector3d(T.getOrigin().x(), T.getOrigin().y(), T.getOrigin().z());
  return X;
}

Eigen::Isometry3d Translation(const Eigen::Vector3d& p) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = p;
  return X;
}

// Owns everything a Bullet world needs, destroyed in reverse order.
struct World {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &configuration};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btMotionState>> motion_states;
  std::vector<std::unique_ptr<btRigidBody>> bodies;

  ~World() {
    for (auto& body : bodies) world.removeRigidBody(body.get());
  }

  btRigidBody* Add(btCollisionShape* shape, double mass, const btTransform& X_WB, double friction) {
    btVector3 inertia(0, 0, 0);
    if (mass > 0) shape->calculateLocalInertia(mass, inertia);
    motion_states.push_back(std::make_unique<btDefaultMotionState>(X_WB));
    btRigidBody::btRigidBodyConstructionInfo info(mass, motion_states.back().get(), shape, inertia);
    info.m_friction = friction;
    info.m_rollingFriction = 0.01;
    info.m_restitution = 0.0;
    bodies.push_back(std::make_unique<btRigidBody>(info));
    world.addRigidBody(bodies.back().get());
    return bodies.back().get();
  }
};

// 9 significant digits: nanometres, and a file a person can read.
std::string Short(double value) {
  std::ostringstream text;
  text.precision(9);
  text << (std::abs(value) < 1e-12 ? 0.0 : value);
  return text.str();
}

}  // namespace

SettleResult SettleScene(Scene& scene, const SceneGeneratorParams& params) {
  World w;
  w.world.setGravity(btVector3(0, 0, -9.81));
  std::mt19937_64 random(static_cast<uint64_t>(params.seed));
  std::uniform_real_distribution<double> unit(-1.0, 1.0);

  struct Dynamic {
    SceneObject* object;
    btRigidBody* body;
    Eigen::Isometry3d X_OB;  // body frame (bounding-box centre) in O
  };
  std::vector<Dynamic> dynamics;
  for (auto& object : scene.objects) {
    if (object.mesh.triangles.empty())
      throw std::invalid_argument("scene generator: object '" + object.name + "' has no triangles");
    const Eigen::AlignedBox3d box = Bounds(object.mesh);
    const Eigen::Isometry3d X_OB = Translation(box.center());
    if (object.is_table || object.is_wall) {
      const Eigen::Vector3d half = box.sizes() / 2;
      w.shapes.push_back(std::make_unique<btBoxShape>(btVector3(half.x(), half.y(), half.z())));
      w.Add(w.shapes.back().get(), 0.0, ToBullet(object.X_WO * X_OB), params.friction);
      continue;
    }
    auto compound = std::make_unique<btCompoundShape>();
    double volume = 0;
    for (const Mesh& part : ConnectedComponents(object.mesh)) {
      auto hull = std::make_unique<btConvexHullShape>();
      for (const auto& v : part.vertices) {
        const Eigen::Vector3d p_B = v.cast<double>() - box.center();
        hull->addPoint(btVector3(p_B.x(), p_B.y(), p_B.z()), false);
      }
      hull->recalcLocalAabb();
      hull->setMargin(params.collision_margin_m);
      compound->addChildShape(btTransform::getIdentity(), hull.get());
      w.shapes.push_back(std::move(hull));
      volume += std::abs(SignedVolume(part));
    }
    // Mass only scales the dynamics; keep it sane for flat or open meshes.
    const double mass = std::max(params.density_kg_m3 * volume, 0.01);
    Eigen::Isometry3d X_WO = object.X_WO;
    X_WO.translation() += Eigen::Vector3d(params.xy_jitter_m * unit(random),
                                          params.xy_jitter_m * unit(random), params.drop_height_m);
    const double yaw = params.yaw_jitter_deg * std::numbers::pi / 180 * unit(random);
    X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * X_WO.linear();
    btRigidBody* body = w.Add(compound.get(), mass, ToBullet(X_WO * X_OB), params.friction);
    w.shapes.push_back(std::move(compound));
    dynamics.push_back({&object, body, X_OB});
  }

  SettleResult result;
  double at_rest_s = 0;
  const int max_steps = static_cast<int>(std::ceil(params.max_time_s / params.time_step_s));
  for (int step = 0; step < max_steps && !dynamics.empty(); ++step) {
    w.world.stepSimulation(params.time_step_s, 1, params.time_step_s);
    result.simulated_s += params.time_step_s;
    bool all_rest = true;
    for (const auto& d : dynamics) {
      all_rest &= !d.body->isActive() || (d.body->getLinearVelocity().length() < params.settle_speed &&
                                          d.body->getAngularVelocity().length() < params.settle_speed);
    }
    at_rest_s = all_rest ? at_rest_s + params.time_step_s : 0;
    if (at_rest_s >= params.settle_time_s) {
      result.settled = true;
      break;
    }
  }
  if (dynamics.empty()) result.settled = true;
  for (const auto& d : dynamics) {
    d.object->X_WO = FromBullet(d.body->getWorldTransform()) * d.X_OB.inverse();
  }
  return result;
}

YAML::Node WithSettledPoses(const YAML::Node& root, const Scene& scene, const std::string& in_dir,
                            const std::string& out_dir) {
  namespace fs = std::filesystem;
  YAML::Node out = YAML::Clone(root);
  YAML::Node objects = out["objects"];
  size_t i = 0;
  for (const auto& object : scene.objects) {
    if (object.is_table || object.is_wall) continue;
    if (!objects || i >= objects.size())
      throw std::invalid_argument("WithSettledPoses: scene and file disagree");
    YAML::Node pose(YAML::NodeType::Map);
    const Eigen::Vector3d p = object.X_WO.translation();
    const Eigen::Quaterniond q(object.X_WO.linear());
    YAML::Node xyz, quaternion;
    for (double value : {p.x(), p.y(), p.z()}) xyz.push_back(Short(value));
    for (double value : {q.w(), q.x(), q.y(), q.z()}) quaternion.push_back(Short(value));
    xyz.SetStyle(YAML::EmitterStyle::Flow);
    quaternion.SetStyle(YAML::EmitterStyle::Flow);
    pose["xyz"] = xyz;
    pose["quaternion"] = quaternion;
    objects[i]["pose"] = pose;
    if (YAML::Node file = objects[i]["mesh"]["file"];
        file && file.IsScalar() && fs::path(file.Scalar()).is_relative()) {
      const fs::path absolute = fs::absolute(fs::path(in_dir) / file.Scalar());
      objects[i]["mesh"]["file"] =
          fs::relative(absolute, fs::absolute(out_dir.empty() ? "." : out_dir)).string();
    }
    ++i;
  }
  return out;
}

Scene GenerateScene(const std::string& in_file, const SceneGeneratorParams& params,
                    const std::string& out_file) {
  namespace fs = std::filesystem;
  const YAML::Node root = config::LoadYamlFile(in_file);
  Scene scene = LoadScene(in_file);
  const SettleResult result = SettleScene(scene, params);
  const YAML::Node settled = WithSettledPoses(root, scene, fs::path(in_file).parent_path().string(),
                                              fs::path(out_file).parent_path().string());
  YAML::Emitter emitter;
  emitter << settled;
  std::ofstream out(out_file);
  if (!out) throw std::runtime_error("scene generator: cannot write " + out_file);
  out << "# generated by frontel-scene-gen from " << fs::path(in_file).filename().string() << ", seed "
      << params.seed << ", " << (result.settled ? "settled" : "NOT settled") << " after "
      << result.simulated_s << " s\n"
      << emitter.c_str() << "\n";
  if (!out) throw std::runtime_error("scene generator: error writing " + out_file);
  return scene;
}

}  // namespace frontel::sim
