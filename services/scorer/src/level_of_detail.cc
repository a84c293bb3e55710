#include "frontel/scorer/level_of_detail.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <tuple>

namespace frontel::scorer {
namespace {

// The signed dominant axis of a normal: 0..5 (+x, -x, +y, -y, +z, -z).
int DominantAxis(const Eigen::Vector3f& n) {
  int a = 0;
  n.cwiseAbs().maxCoeff(&a);
  return 2 * a + (n[a] < 0 ? 1 : 0);
}

}  // namespace

void BuildLevelOfDetail(DiskBlock* block, double merge_m) {
  if (!(merge_m > 0) || !std::isfinite(merge_m))
    throw std::invalid_argument("level of detail: merge_m must be finite and > 0, got " +
                                std::to_string(merge_m));
  // Buckets in key order, so the merged disks do not depend on the disks' order within a bucket's key.
  using Key = std::tuple<int, int32_t, int32_t, int32_t, int>;  // kind, cube, normal axis
  std::map<Key, std::vector<const Disk*>> buckets;
  for (const Disk& d : block->disks) {
    Key key{d.frontel ? 1 : 0, static_cast<int32_t>(std::floor(d.p_W.x() / merge_m)),
            static_cast<int32_t>(std::floor(d.p_W.y() / merge_m)),
            static_cast<int32_t>(std::floor(d.p_W.z() / merge_m)), DominantAxis(d.n_W)};
    buckets[key].push_back(&d);
  }
  block->lod_disks.clear();
  block->lod_disks.reserve(buckets.size());
  block->lod_radius_m = 0;
  block->lod_max_disk_radius_m = 0;
  for (const auto& [key, members] : buckets) {
    Disk merged = *members.front();
    if (members.size() > 1) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
      for (const Disk* d : members) {
        c += d->p_W.cast<double>();
        n += d->n_W.cast<double>();
      }
      c /= static_cast<double>(members.size());
      // Same dominant signed axis: the sum cannot vanish (its dominant component only adds up).
      n.normalize();
      double radius = 0;
      for (const Disk* d : members)
        radius = std::max(radius, (d->p_W.cast<double>() - c).norm() + d->radius_m);
      merged.p_W = c.cast<float>();
      merged.n_W = n.cast<float>();
      merged.radius_m = static_cast<float>(radius);
    }
    block->lod_radius_m =
        std::max(block->lod_radius_m, (merged.p_W - block->center_W).norm() + merged.radius_m);
    block->lod_max_disk_radius_m = std::max(block->lod_max_disk_radius_m, merged.radius_m);
    block->lod_disks.push_back(merged);
  }
}

}  // namespace frontel::scorer
