#pragma once
// Points hashed into cubic cells, for counting and finding neighbours within
// a radius no larger than the cell edge (27 cells per query).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace frontel::eval {

/// The cube of a grid holding a point: floor(p / cell) on each axis.
using CellKey = std::array<int32_t, 3>;
struct CellKeyHash {
  size_t operator()(const CellKey& k) const {
    return (static_cast<size_t>(k[0]) * 73856093u) ^ (static_cast<size_t>(k[1]) * 19349663u) ^
           (static_cast<size_t>(k[2]) * 83492791u);
  }
};
CellKey CellOf(const Eigen::Vector3d& p, double cell_m);

class PointGrid {
 public:
  /// Throws std::invalid_argument unless cell_m > 0.
  explicit PointGrid(double cell_m);

  void Add(const Eigen::Vector3f& p);
  size_t size() const { return size_; }
  double cell_m() const { return cell_m_; }

  /// Points within radius_m (<= cell_m) of p, the boundary included.
  int64_t CountWithin(const Eigen::Vector3f& p, double radius_m) const;
  /// Whether a point lies within radius_m (<= cell_m); stops at the first.
  bool AnyWithin(const Eigen::Vector3f& p, double radius_m) const;
  /// Distance to the nearest point if one lies within radius_m (<= cell_m), else a negative number.
  double NearestWithin(const Eigen::Vector3f& p, double radius_m) const;

 private:
  /// Calls visit(q) for the points of the 27 cells around p until it returns false.
  template <class Visit>
  void ForNeighbours(const Eigen::Vector3f& p, double radius_m, const Visit& visit) const;

  double cell_m_;
  size_t size_ = 0;
  std::unordered_map<CellKey, std::vector<Eigen::Vector3f>, CellKeyHash> cells_;
};

/// Point counts on a dense grid over a box, with prefix sums along x: the
/// points whose cell centre lies within a radius of a query, in one sum per
/// row of cells (for Q_t, where G holds millions of points).
class CountGrid {
 public:
  /// Throws std::invalid_argument for a bad cell or a box of over 2^28 cells.
  CountGrid(const Eigen::AlignedBox3d& box, double cell_m);
  /// Points outside the box are ignored.
  void Add(const Eigen::Vector3f& p);
  /// After the last Add, before the first count.
  void Finish();
  /// Points whose cell centre lies within radius_m of p.
  int64_t CountWithin(const Eigen::Vector3f& p, double radius_m) const;
  int64_t size() const { return added_; }

 private:
  size_t Row(int iy, int iz) const { return (static_cast<size_t>(iz) * ny_ + iy) * (nx_ + 1); }

  Eigen::Vector3d origin_;
  double cell_m_;
  int nx_, ny_, nz_;
  std::vector<int32_t> prefix_;  ///< per row of x: nx + 1 running counts, the first 0
  int64_t added_ = 0;
  bool finished_ = false;
};

}  // namespace frontel::eval
