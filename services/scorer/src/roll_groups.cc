#include "frontel/scorer/roll_groups.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>

namespace frontel::scorer {
namespace {

// Views whose centres, optical axes and volumes agree this closely share a render.
constexpr double kSameCentreM = 1e-6;
constexpr double kSameAxis = 1e-6;
// Roll angles are keyed to this, rad, to reuse lookup tables across viewpoints.
constexpr double kRollKeyRad = 1e-9;

}  // namespace

std::shared_ptr<RollImage> MakeRollImage(const PinholeCamera& c, const std::vector<Eigen::Matrix3d>& R_C0Ck) {
  auto image = std::make_shared<RollImage>();
  // Normalised base-frame coordinates of a roll pixel (u, v).
  auto base_xy = [&](const Eigen::Matrix3d& R, double u, double v) {
    const Eigen::Vector3d d = R * Eigen::Vector3d((u - c.cx) / c.fx, (v - c.cy) / c.fy, 1);
    return Eigen::Vector2d(d.x() / d.z(), d.y() / d.z());
  };
  Eigen::AlignedBox2d box;
  for (const auto& R : R_C0Ck) {
    for (double u : {-0.5, c.width - 0.5}) {
      for (double v : {-0.5, c.height - 0.5}) box.extend(base_xy(R, u, v));
    }
  }
  // Same focal length on both axes (the finer of the roll's), so no roll loses resolution.
  const double focal = std::max(c.fx, c.fy);
  image->focal = focal;
  // Principal point an integer number of pixels from the roll's, so the
  // first roll (and with fx = fy those by multiples of 90 degrees) maps pixel
  // centre to pixel centre exactly.
  image->cx = c.cx + std::ceil(-focal * box.min().x() - c.cx) + 1;
  image->cy = c.cy + std::ceil(-focal * box.min().y() - c.cy) + 1;
  // The float principal point, as the renderers use it.
  const float cx = static_cast<float>(image->cx), cy = static_cast<float>(image->cy);
  image->width = static_cast<int>(std::ceil(cx + focal * box.max().x())) + 2;
  image->height = static_cast<int>(std::ceil(cy + focal * box.max().y())) + 2;
  const int w = image->width, h = image->height;
  image->row_lo.assign(static_cast<size_t>(h), w);
  image->row_hi.assign(static_cast<size_t>(h), -1);
  for (const auto& R : R_C0Ck) {
    std::vector<int32_t> lookup(static_cast<size_t>(c.width) * c.height);
    for (int v = 0; v < c.height; ++v) {
      for (int u = 0; u < c.width; ++u) {
        const Eigen::Vector2d xy = base_xy(R, u, v);
        const int i = std::clamp(static_cast<int>(std::lround(focal * xy.x() + cx)), 0, w - 1);
        const int j = std::clamp(static_cast<int>(std::lround(focal * xy.y() + cy)), 0, h - 1);
        lookup[static_cast<size_t>(v) * c.width + u] = j * w + i;
        image->row_lo[j] = std::min(image->row_lo[j], i);
        image->row_hi[j] = std::max(image->row_hi[j], i);
      }
    }
    image->lookup.push_back(std::move(lookup));
  }
  PinholeCamera& cull = image->frustum;
  cull = c;
  cull.width = w;
  cull.height = h;
  cull.fx = cull.fy = focal;
  cull.cx = cx;
  cull.cy = cy;
  cull.min_range_m = 0;
  return image;
}

std::vector<std::vector<size_t>> GroupRolls(const std::vector<View>& views) {
  std::vector<std::vector<size_t>> groups;
  for (size_t v = 0; v < views.size(); ++v) {
    const View& a = views[v];
    bool placed = false;
    for (auto& group : groups) {
      const View& b = views[group.front()];
      if ((a.X_WC.translation() - b.X_WC.translation()).norm() <= kSameCentreM &&
          (a.X_WC.linear().col(2) - b.X_WC.linear().col(2)).norm() <= kSameAxis &&
          (a.volume_center_W - b.volume_center_W).norm() <= kSameCentreM &&
          std::abs(a.volume_size_m - b.volume_size_m) <= kSameCentreM) {
        group.push_back(v);
        placed = true;
        break;
      }
    }
    if (!placed) groups.push_back({v});
  }
  return groups;
}

std::vector<RenderItem> PlanRenders(const PinholeCamera& camera, const std::vector<View>& views,
                                    bool roll_sharing) {
  std::vector<RenderItem> items;
  if (!roll_sharing) {
    for (size_t v = 0; v < views.size(); ++v) items.push_back({{v}, nullptr});
    return items;
  }
  std::map<std::vector<int64_t>, std::shared_ptr<const RollImage>> by_rolls;
  for (auto& group : GroupRolls(views)) {
    RenderItem item;
    item.views = std::move(group);
    if (item.views.size() > 1) {
      const Eigen::Matrix3d R_WC0 = views[item.views.front()].X_WC.linear();
      std::vector<Eigen::Matrix3d> R_C0Ck;
      std::vector<int64_t> key;
      for (size_t v : item.views) {
        R_C0Ck.push_back(R_WC0.transpose() * views[v].X_WC.linear());
        const double angle = std::atan2(R_C0Ck.back()(1, 0), R_C0Ck.back()(0, 0));
        key.push_back(std::llround(angle / kRollKeyRad));
      }
      auto& image = by_rolls[key];
      if (!image) {
        auto made = MakeRollImage(camera, R_C0Ck);
        made->roll_key = key;
        image = std::move(made);
      }
      item.rolls = image;
    }
    items.push_back(std::move(item));
  }
  return items;
}

}  // namespace frontel::scorer
