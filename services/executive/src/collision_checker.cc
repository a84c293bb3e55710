#include "frontel/executive/collision_checker.h"

#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/geometry/octree/octree.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>

#include <set>

namespace frontel::executive {
namespace {

struct LinkPart {
  int link = 0;  // index into robot.links()
  Eigen::Isometry3d X_LS;
  std::unique_ptr<fcl::CollisionObjectd> object;
};

struct Owner {
  bool robot = false;
  int link = -1;
  std::string name;
};

}  // namespace

struct CollisionChecker::Impl {
  const robot::RobotModel& robot;
  CollisionParams params;
  std::vector<LinkPart> parts;
  std::vector<std::unique_ptr<fcl::CollisionObjectd>> environment;
  std::vector<std::unique_ptr<Owner>> owners;
  std::set<std::pair<int, int>> skipped_pairs;  // link index pairs not checked
  fcl::DynamicAABBTreeCollisionManagerd robot_manager;
  fcl::DynamicAABBTreeCollisionManagerd environment_manager;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();

  Impl(const robot::RobotModel& r, const CollisionParams& p) : robot(r), params(p) {}

  Owner* NewOwner(bool is_robot, int link, std::string name) {
    owners.push_back(std::make_unique<Owner>(Owner{is_robot, link, std::move(name)}));
    return owners.back().get();
  }

  void Place(const Eigen::VectorXd& q) {
    const auto poses = robot.LinkPoses(q);
    for (auto& part : parts) {
      const Eigen::Isometry3d X = X_WB * poses[part.link] * part.X_LS;
      part.object->setTransform(X.linear(), X.translation());
      part.object->computeAABB();  // FCL does not refresh the AABB on setTransform
    }
    robot_manager.update();
  }
};

CollisionChecker::CollisionChecker(const robot::RobotModel& robot, const CollisionParams& params)
    : impl_(std::make_unique<Impl>(robot, params)) {
  Impl& m = *impl_;
  const auto& links = robot.links();
  auto index_of = [&](const std::string& name) {
    for (size_t i = 0; i < links.size(); ++i) {
      if (links[i].link == name) return static_cast<int>(i);
    }
    throw std::invalid_argument("collision: allowed pair names unknown link '" + name + "'");
  };
  for (size_t i = 0; i < links.size(); ++i) {
    // Links no joint moves (the base on the floor) cannot change a verdict.
    if (links[i].moved_by_joints == 0) continue;
    for (const auto& s : links[i].shapes) {
      std::shared_ptr<fcl::CollisionGeometryd> geometry;
      const double p = params.padding_m;
      switch (s.type) {
        case robot::CollisionShape::Type::kBox:
          geometry = std::make_shared<fcl::Boxd>(s.size.x() + 2 * p, s.size.y() + 2 * p, s.size.z() + 2 * p);
          break;
        case robot::CollisionShape::Type::kCylinder:
          geometry = std::make_shared<fcl::Cylinderd>(s.size.x() + p, s.size.y() + 2 * p);
          break;
        case robot::CollisionShape::Type::kSphere:
          geometry = std::make_shared<fcl::Sphered>(s.size.x() + p);
          break;
      }
      LinkPart part{static_cast<int>(i), s.X_LS, std::make_unique<fcl::CollisionObjectd>(geometry)};
      part.object->setUserData(m.NewOwner(true, static_cast<int>(i), links[i].link));
      m.robot_manager.registerObject(part.object.get());
      m.parts.push_back(std::move(part));
    }
  }
  m.robot_manager.setup();
  // Parent-child pairs touch by construction; links moved by the same joints are one body.
  for (size_t a = 0; a < links.size(); ++a) {
    for (size_t b = a + 1; b < links.size(); ++b) {
      if (std::abs(links[a].moved_by_joints - links[b].moved_by_joints) <= 1) {
        m.skipped_pairs.insert({static_cast<int>(a), static_cast<int>(b)});
      }
    }
  }
  for (const auto& pair : params.allowed_pairs) {
    const auto slash = pair.find('/');
    if (slash == std::string::npos)
      throw std::invalid_argument("collision: allowed pair '" + pair + "' is not 'a/b'");
    const int a = index_of(pair.substr(0, slash)), b = index_of(pair.substr(slash + 1));
    m.skipped_pairs.insert({std::min(a, b), std::max(a, b)});
  }
}

CollisionChecker::~CollisionChecker() = default;

void CollisionChecker::SetFixtures(const std::vector<FixtureBox>& boxes) {
  Impl& m = *impl_;
  m.environment_manager.clear();
  m.environment.erase(
      std::remove_if(m.environment.begin(), m.environment.end(),
                     [](const auto& o) { return static_cast<Owner*>(o->getUserData())->link != -2; }),
      m.environment.end());
  for (const auto& box : boxes) {
    auto object = std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Boxd>(box.size.x(), box.size.y(), box.size.z()), box.X_WB.linear(),
        box.X_WB.translation());
    object->computeAABB();
    object->setUserData(m.NewOwner(false, -1, box.name));
    m.environment.push_back(std::move(object));
  }
  for (auto& o : m.environment) m.environment_manager.registerObject(o.get());
  m.environment_manager.setup();
}

void CollisionChecker::SetBasePose(const Eigen::Isometry3d& X_WB) { impl_->X_WB = X_WB; }

void CollisionChecker::SetCollisionMap(std::shared_ptr<const octomap::OcTree> tree) {
  Impl& m = *impl_;
  m.environment_manager.clear();
  m.environment.erase(
      std::remove_if(m.environment.begin(), m.environment.end(),
                     [](const auto& o) { return static_cast<Owner*>(o->getUserData())->link == -2; }),
      m.environment.end());
  if (tree) {
    auto object = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(tree));
    object->computeAABB();
    object->setUserData(m.NewOwner(false, -2, "collision map"));
    m.environment.push_back(std::move(object));
  }
  for (auto& o : m.environment) m.environment_manager.registerObject(o.get());
  m.environment_manager.setup();
}

namespace {

/// Calls fn(centre) for every max-depth cell of an occupied leaf inside
/// [lo, hi]: a pruned leaf stands for many cells, visited one by one.
template <class Fn>
void ForEachOccupiedCell(const octomap::OcTree& tree, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                         const Fn& fn) {
  const double cell = tree.getResolution();
  const octomap::point3d bmin(lo.x(), lo.y(), lo.z()), bmax(hi.x(), hi.y(), hi.z());
  for (auto it = tree.begin_leafs_bbx(bmin, bmax), end = tree.end_leafs_bbx(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const double half = it.getSize() / 2;
    const octomap::point3d c = it.getCoordinate();
    Eigen::Vector3d from, to;
    for (int k = 0; k < 3; ++k) {
      from[k] = std::max(c(k) - half + cell / 2, lo[k]);
      to[k] = std::min(c(k) + half - cell / 2, hi[k]);
    }
    for (double x = from.x(); x <= to.x() + 1e-9; x += cell) {
      for (double y = from.y(); y <= to.y() + 1e-9; y += cell) {
        for (double z = from.z(); z <= to.z() + 1e-9; z += cell) {
          fn(tree.keyToCoord(tree.coordToKey(x, y, z)));
        }
      }
    }
  }
}

/// Marks the cells free; returns how many were occupied.
size_t MarkFree(octomap::OcTree& tree, const std::vector<octomap::point3d>& cells) {
  size_t freed = 0;
  for (const auto& p : cells) {
    const octomap::OcTreeNode* node = tree.search(p);
    if (node == nullptr || !tree.isNodeOccupied(node)) continue;
    tree.setNodeValue(p, tree.getClampingThresMinLog());  // known free (expands a pruned leaf)
    ++freed;
  }
  return freed;
}

}  // namespace

size_t CollisionChecker::FreeCellsOccupiedByArm(octomap::OcTree& tree,
                                                const std::vector<Eigen::VectorXd>& configurations) {
  Impl& m = *impl_;
  size_t freed = 0;
  const double cell = tree.getResolution();
  auto box = std::make_shared<fcl::Boxd>(cell, cell, cell);
  std::vector<octomap::point3d> doomed;
  for (const auto& q : configurations) {
    m.Place(q);
    doomed.clear();
    for (const auto& part : m.parts) {
      const fcl::AABBd& aabb = part.object->getAABB();
      ForEachOccupiedCell(tree, aabb.min_, aabb.max_, [&](const octomap::point3d& center) {
        fcl::CollisionObjectd cell_object(box, Eigen::Matrix3d::Identity(),
                                          Eigen::Vector3d(center.x(), center.y(), center.z()));
        fcl::CollisionRequestd request;
        fcl::CollisionResultd result;
        if (fcl::collide(part.object.get(), &cell_object, request, result) > 0) doomed.push_back(center);
      });
    }
    freed += MarkFree(tree, doomed);
  }
  tree.prune();
  return freed;
}

size_t CollisionChecker::FreeCellsInBox(octomap::OcTree& tree, const Eigen::Vector3d& min_W,
                                        const Eigen::Vector3d& max_W) {
  std::vector<octomap::point3d> cells;
  ForEachOccupiedCell(tree, min_W, max_W, [&](const octomap::point3d& c) { cells.push_back(c); });
  const size_t freed = MarkFree(tree, cells);
  tree.prune();
  return freed;
}

bool CollisionChecker::InCollision(const Eigen::VectorXd& q, std::string* what) {
  Impl& m = *impl_;
  m.Place(q);
  struct Data {
    Impl* impl = nullptr;
    bool hit = false;
    std::string pair;
  } data;
  data.impl = &m;
  auto callback = [](fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* user) {
    auto* d = static_cast<Data*>(user);
    if (d->hit) return true;
    const auto* a = static_cast<Owner*>(o1->getUserData());
    const auto* b = static_cast<Owner*>(o2->getUserData());
    if (a->robot && b->robot) {
      if (a->link == b->link) return false;
      if (d->impl->skipped_pairs.count({std::min(a->link, b->link), std::max(a->link, b->link)}))
        return false;
    }
    fcl::CollisionRequestd request;
    fcl::CollisionResultd result;
    if (fcl::collide(o1, o2, request, result) > 0) {
      d->hit = true;
      d->pair = a->robot ? a->name + " / " + b->name : b->name + " / " + a->name;
    }
    return d->hit;
  };
  if (!m.environment.empty()) m.robot_manager.collide(&m.environment_manager, &data, callback);
  if (!data.hit) m.robot_manager.collide(&data, callback);
  if (what != nullptr) *what = data.pair;
  return data.hit;
}

bool CollisionChecker::SegmentFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double step_rad,
                                   std::string* what) {
  const int steps = std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / step_rad)));
  for (int s = 0; s <= steps; ++s) {
    if (InCollision(a + (b - a) * (static_cast<double>(s) / steps), what)) return false;
  }
  return true;
}

}  // namespace frontel::executive
