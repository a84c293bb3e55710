#include "frontel/sim/contact_checker.h"

#include <btBulletCollisionCommon.h>

#include <algorithm>
#include <set>

namespace frontel::sim {
namespace {

constexpr int kRobotGroup = 1;
constexpr int kSceneGroup = 2;

btTransform ToBullet(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d& R = X.linear();
  btMatrix3x3 basis(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
  return btTransform(basis, btVector3(X.translation().x(), X.translation().y(), X.translation().z()));
}

}  // namespace

struct ContactChecker::World {
  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher{&configuration};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &configuration};
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btTriangleMesh>> meshes;
  std::vector<std::unique_ptr<btCollisionObject>> objects;
  std::vector<int> link_of_object;  // robot objects: index into robot.links(); scene: -1
  std::vector<std::string> names;   // per object: link or scene object name
  std::vector<btCollisionObject*> robot_objects;

  ~World() {
    for (auto& o : objects) world.removeCollisionObject(o.get());
  }
};

ContactChecker::ContactChecker(const robot::RobotModel& robot, const Scene& scene,
                               std::vector<std::string> ignored_links)
    : robot_(robot), world_(std::make_unique<World>()) {
  World& w = *world_;
  for (size_t i = 0; i < robot.links().size(); ++i) {
    const auto& link = robot.links()[i];
    if (link.shapes.empty() ||
        std::find(ignored_links.begin(), ignored_links.end(), link.link) != ignored_links.end()) {
      continue;
    }
    auto compound = std::make_unique<btCompoundShape>();
    for (const auto& s : link.shapes) {
      std::unique_ptr<btCollisionShape> child;
      switch (s.type) {
        case robot::CollisionShape::Type::kBox:
          child = std::make_unique<btBoxShape>(btVector3(s.size.x() / 2, s.size.y() / 2, s.size.z() / 2));
          break;
        case robot::CollisionShape::Type::kCylinder:
          child = std::make_unique<btCylinderShapeZ>(btVector3(s.size.x(), s.size.x(), s.size.y() / 2));
          break;
        case robot::CollisionShape::Type::kSphere:
          child = std::make_unique<btSphereShape>(s.size.x());
          break;
      }
      child->setMargin(0);
      compound->addChildShape(ToBullet(s.X_LS), child.get());
      w.shapes.push_back(std::move(child));
    }
    auto object = std::make_unique<btCollisionObject>();
    object->setCollisionShape(compound.get());
    w.shapes.push_back(std::move(compound));
    w.world.addCollisionObject(object.get(), kRobotGroup, kSceneGroup);
    w.robot_objects.push_back(object.get());
    w.link_of_object.push_back(static_cast<int>(i));
    w.names.push_back(link.link);
    object->setUserIndex(static_cast<int>(w.names.size()) - 1);
    w.objects.push_back(std::move(object));
  }
  for (const auto& scene_object : scene.objects) {
    if (scene_object.mesh.triangles.empty()) continue;
    auto mesh = std::make_unique<btTriangleMesh>();
    const auto& v = scene_object.mesh.vertices;
    for (const auto& t : scene_object.mesh.triangles) {
      mesh->addTriangle(btVector3(v[t[0]].x(), v[t[0]].y(), v[t[0]].z()),
                        btVector3(v[t[1]].x(), v[t[1]].y(), v[t[1]].z()),
                        btVector3(v[t[2]].x(), v[t[2]].y(), v[t[2]].z()));
    }
    auto shape = std::make_unique<btBvhTriangleMeshShape>(mesh.get(), true);
    shape->setMargin(0);
    auto object = std::make_unique<btCollisionObject>();
    object->setCollisionShape(shape.get());
    object->setWorldTransform(ToBullet(scene_object.X_WO));
    w.world.addCollisionObject(object.get(), kSceneGroup, kRobotGroup);
    w.link_of_object.push_back(-1);
    w.names.push_back(scene_object.name);
    object->setUserIndex(static_cast<int>(w.names.size()) - 1);
    w.meshes.push_back(std::move(mesh));
    w.shapes.push_back(std::move(shape));
    w.objects.push_back(std::move(object));
  }
}

ContactChecker::~ContactChecker() = default;

std::vector<std::string> ContactChecker::Contacts(const Eigen::VectorXd& q) {
  World& w = *world_;
  const auto poses = robot_.LinkPoses(q);
  for (size_t k = 0; k < w.robot_objects.size(); ++k) {
    w.robot_objects[k]->setWorldTransform(ToBullet(X_WB_ * poses[w.link_of_object[k]]));
  }
  w.world.updateAabbs();
  w.world.performDiscreteCollisionDetection();
  std::set<std::string> pairs;
  const int manifolds = w.dispatcher.getNumManifolds();
  for (int m = 0; m < manifolds; ++m) {
    const btPersistentManifold* manifold = w.dispatcher.getManifoldByIndexInternal(m);
    bool touching = false;
    for (int c = 0; c < manifold->getNumContacts(); ++c) {
      if (manifold->getContactPoint(c).getDistance() < 0) touching = true;
    }
    if (!touching) continue;
    const int a = manifold->getBody0()->getUserIndex(), b = manifold->getBody1()->getUserIndex();
    const bool a_robot = w.link_of_object[a] >= 0;
    pairs.insert(a_robot ? w.names[a] + " / " + w.names[b] : w.names[b] + " / " + w.names[a]);
  }
  return {pairs.begin(), pairs.end()};
}

}  // namespace frontel::sim
