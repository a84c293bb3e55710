#include "frontel/eval/point_grid.h"

#include <cmath>
#include <stdexcept>

namespace frontel::eval {

PointGrid::PointGrid(double cell_m) : cell_m_(cell_m) {
  if (!(cell_m > 0) || !std::isfinite(cell_m)) throw std::invalid_argument("PointGrid: cell_m must be > 0");
}

CellKey CellOf(const Eigen::Vector3d& p, double cell_m) {
  const Eigen::Vector3d c = (p / cell_m).array().floor();
  return {static_cast<int32_t>(c.x()), static_cast<int32_t>(c.y()), static_cast<int32_t>(c.z())};
}

void PointGrid::Add(const Eigen::Vector3f& p) {
  cells_[CellOf(p.cast<double>(), cell_m_)].push_back(p);
  ++size_;
}

template <class Visit>
void PointGrid::ForNeighbours(const Eigen::Vector3f& p, double radius_m, const Visit& visit) const {
  if (radius_m > cell_m_ * (1 + 1e-9)) throw std::invalid_argument("PointGrid: radius larger than the cell");
  const CellKey k = CellOf(p.cast<double>(), cell_m_);
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find({k[0] + dx, k[1] + dy, k[2] + dz});
        if (it == cells_.end()) continue;
        for (const Eigen::Vector3f& q : it->second) {
          if (!visit(q)) return;
        }
      }
    }
  }
}

int64_t PointGrid::CountWithin(const Eigen::Vector3f& p, double radius_m) const {
  const double r2 = radius_m * radius_m;
  int64_t n = 0;
  ForNeighbours(p, radius_m, [&](const Eigen::Vector3f& q) {
    n += (q - p).cast<double>().squaredNorm() <= r2;
    return true;
  });
  return n;
}

bool PointGrid::AnyWithin(const Eigen::Vector3f& p, double radius_m) const {
  const double r2 = radius_m * radius_m;
  bool found = false;
  ForNeighbours(p, radius_m, [&](const Eigen::Vector3f& q) {
    found = (q - p).cast<double>().squaredNorm() <= r2;
    return !found;
  });
  return found;
}

double PointGrid::NearestWithin(const Eigen::Vector3f& p, double radius_m) const {
  double best = radius_m * radius_m;
  bool found = false;
  ForNeighbours(p, radius_m, [&](const Eigen::Vector3f& q) {
    const double d2 = (q - p).cast<double>().squaredNorm();
    if (d2 <= best) {
      best = d2;
      found = true;
    }
    return true;
  });
  return found ? std::sqrt(best) : -1.0;
}

CountGrid::CountGrid(const Eigen::AlignedBox3d& box, double cell_m) : origin_(box.min()), cell_m_(cell_m) {
  if (!(cell_m > 0) || !std::isfinite(cell_m)) throw std::invalid_argument("CountGrid: cell_m must be > 0");
  const Eigen::Vector3d n = (box.sizes() / cell_m).array().ceil().max(1.0);
  if (!n.allFinite() || n.prod() > double(1 << 28)) throw std::invalid_argument("CountGrid: box too large");
  nx_ = static_cast<int>(n.x());
  ny_ = static_cast<int>(n.y());
  nz_ = static_cast<int>(n.z());
  prefix_.assign(static_cast<size_t>(nx_ + 1) * ny_ * nz_, 0);
}

void CountGrid::Add(const Eigen::Vector3f& p) {
  if (finished_) throw std::logic_error("CountGrid: Add after Finish");
  const Eigen::Vector3d c = ((p.cast<double>() - origin_) / cell_m_).array().floor();
  if (c.x() < 0 || c.y() < 0 || c.z() < 0 || c.x() >= nx_ || c.y() >= ny_ || c.z() >= nz_) return;
  ++prefix_[Row(static_cast<int>(c.y()), static_cast<int>(c.z())) + static_cast<size_t>(c.x()) + 1];
  ++added_;
}

void CountGrid::Finish() {
  for (int iz = 0; iz < nz_; ++iz) {
    for (int iy = 0; iy < ny_; ++iy) {
      int32_t* row = &prefix_[Row(iy, iz)];
      for (int ix = 1; ix <= nx_; ++ix) row[ix] += row[ix - 1];
    }
  }
  finished_ = true;
}

int64_t CountGrid::CountWithin(const Eigen::Vector3f& p, double radius_m) const {
  if (!finished_) throw std::logic_error("CountGrid: count before Finish");
  // Cell i's centre is origin + (i + 1/2) cell; those within r of p, row by row.
  const Eigen::Vector3d q = (p.cast<double>() - origin_) / cell_m_ - Eigen::Vector3d::Constant(0.5);
  const double r = radius_m / cell_m_;
  int64_t n = 0;
  const int z0 = std::max(0, static_cast<int>(std::ceil(q.z() - r))),
            z1 = std::min(nz_ - 1, static_cast<int>(std::floor(q.z() + r)));
  for (int iz = z0; iz <= z1; ++iz) {
    const double dz2 = (iz - q.z()) * (iz - q.z());
    const double ry = std::sqrt(std::max(0.0, r * r - dz2));
    const int y0 = std::max(0, static_cast<int>(std::ceil(q.y() - ry))),
              y1 = std::min(ny_ - 1, static_cast<int>(std::floor(q.y() + ry)));
    for (int iy = y0; iy <= y1; ++iy) {
      const double rem = r * r - dz2 - (iy - q.y()) * (iy - q.y());
      if (rem < 0) continue;
      const double rx = std::sqrt(rem);
      const int x0 = std::max(0, static_cast<int>(std::ceil(q.x() - rx)));
      const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor(q.x() + rx)));
      if (x1 < x0) continue;
      const int32_t* row = &prefix_[Row(iy, iz)];
      n += row[x1 + 1] - row[x0];
    }
  }
  return n;
}

}  // namespace frontel::eval
