#include "frontel/common/volume_grid.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace frontel {
namespace {

constexpr double kMaxOriginVoxels = 1 << 30;  // well inside int, with room for + voxels
constexpr double kCenterToleranceVoxels = 1e-3;

}  // namespace

void VolumeGrid::Validate() const {
  if (voxels < 1 || voxels > (1 << 20))
    throw std::invalid_argument("volume grid: voxels " + std::to_string(voxels) + " not in [1, 2^20]");
  if (!std::isfinite(voxel_m) || !(voxel_m > 0) || voxel_m > 1000) {
    std::ostringstream out;
    out << "volume grid: voxel_m " << voxel_m << " not in (0, 1000] m";
    throw std::invalid_argument(out.str());
  }
  if (snap_voxels < 1 || snap_voxels > (1 << 20))
    throw std::invalid_argument("volume grid: snap_voxels " + std::to_string(snap_voxels) +
                                " not in [1, 2^20]");
}

Eigen::Vector3i VolumeGrid::OriginFor(const Eigen::Vector3d& center_W) const {
  Eigen::Vector3i origin;
  for (int i = 0; i < 3; ++i) {
    const double corner = center_W[i] / voxel_m - voxels / 2.0;  // in voxels
    const double snapped = std::round(corner / snap_voxels) * snap_voxels;
    if (!(std::abs(snapped) <= kMaxOriginVoxels)) {
      std::ostringstream out;
      out << "volume centre [" << center_W.transpose() << "] is "
          << (center_W.allFinite() ? "beyond" : "not finite in") << " the reach of the grid (" << ToString()
          << ")";
      throw std::invalid_argument(out.str());
    }
    origin[i] = static_cast<int>(snapped);
  }
  return origin;
}

Eigen::Vector3d VolumeGrid::CenterOf(const Eigen::Vector3i& origin_k) const {
  return (origin_k.cast<double>().array() + voxels / 2.0) * voxel_m;
}

bool VolumeGrid::IsSnappedCenter(const Eigen::Vector3d& center_W) const {
  if (!center_W.allFinite() || center_W.cwiseAbs().maxCoeff() / voxel_m > kMaxOriginVoxels / 2) return false;
  return (SnappedCenter(center_W) - center_W).cwiseAbs().maxCoeff() <= kCenterToleranceVoxels * voxel_m;
}

std::string VolumeGrid::ToString() const {
  std::ostringstream out;
  out << voxels << " voxels of " << voxel_m << " m (" << Edge() << " m), origin on multiples of "
      << snap_voxels << " voxels";
  return out.str();
}

}  // namespace frontel
