#pragma once
// Roll sharing's plan, the same for both backends (DESIGN.md §4): the views
// of a request grouped by camera centre, optical axis and predicted volume
// (the rolls of one viewpoint); each group of two or more is rendered once
// into a big image of the same focal length that covers every rolled
// frustum, and each roll's gain is summed over its own rotated pixel grid,
// each roll pixel taking the big pixel nearest its centre (same depth, so
// the same weight of eq. 15). Rolls about the optical axis keep every ray's
// angle to the axis, so the big image needs no wider sprites than the
// camera's (eq. 10).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// The big image of one set of roll angles and its per-roll lookups.
struct RollImage {
  int width = 0, height = 0;
  double focal = 0;       ///< px, both axes (the finer of the camera's)
  double cx = 0, cy = 0;  ///< principal point, px
  /// Per big row, the first and last column some roll reads (-1 after the first: none).
  std::vector<int> row_lo, row_hi;
  /// Per roll (in the group's order), camera.width x camera.height entries,
  /// row-major: the big pixel j * width + i nearest that roll pixel's centre.
  std::vector<std::vector<int32_t>> lookup;
  /// The big image's camera, for culling (minimum range 0: the range is counted per pixel).
  PinholeCamera frustum;
  /// The roll angles (units of 1e-9 rad; PlanRenders fills it): with the
  /// camera, they decide the lookups, so a backend may keep uploaded ones.
  std::vector<int64_t> roll_key;
};

/// R_C0Ck: each roll's camera in the first roll's frame (rotations about z).
std::shared_ptr<RollImage> MakeRollImage(const PinholeCamera& camera, const std::vector<Eigen::Matrix3d>& R_C0Ck);

/// Indices of the views grouped by equal camera centre, optical axis and
/// predicted volume (within 1e-6 m / 1e-6 rad), whatever their order in
/// `views`; groups in order of their first view, indices ascending.
std::vector<std::vector<size_t>> GroupRolls(const std::vector<View>& views);

/// One image to render: a single view (rolls null), or the first view of a
/// group of rolls rendered into `rolls`' big image.
struct RenderItem {
  std::vector<size_t> views;  ///< indices into the request's views; front() is rendered
  std::shared_ptr<const RollImage> rolls;
};

/// The images a request needs. Without roll_sharing, or for a group of one,
/// each view alone; groups with the same roll angles share one RollImage.
std::vector<RenderItem> PlanRenders(const PinholeCamera& camera, const std::vector<View>& views,
                                    bool roll_sharing);

}  // namespace frontel::scorer
