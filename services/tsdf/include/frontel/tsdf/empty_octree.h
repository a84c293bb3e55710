#pragma once
// Ω: the octree of empty voxels that left the TSDF volume (paper Sec. III-A,
// after [3]): for each known-empty global voxel its weight w > 0; a voxel
// absent from Ω is unknown. Eight children with one weight collapse into
// their parent, so wide observed-empty regions cost a few nodes, not a dense
// grid of the workspace.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>

namespace frontel::tsdf {

class EmptyOctree {
 public:
  /// Leaves at this edge hold a dense brick of weights when not uniform.
  static constexpr int kBrickEdge = 8;
  static constexpr int kBrickVoxels = kBrickEdge * kBrickEdge * kBrickEdge;
  using Brick = std::array<uint16_t, kBrickVoxels>;
  struct Node;

  /// Global voxel indices in [-2^(depth-1), 2^(depth-1)) on each axis; depth in [4, 20]
  /// (16: ±95 m at 2.9 mm).
  explicit EmptyOctree(int depth = 16);
  ~EmptyOctree();
  EmptyOctree(EmptyOctree&&) noexcept;
  EmptyOctree& operator=(EmptyOctree&&) noexcept;

  /// Sets the weight of voxel k (w = 0 makes it unknown). Throws
  /// std::out_of_range outside the tree's span.
  void Set(const Eigen::Vector3i& k, uint16_t w);
  /// Sets the kBrickEdge³ voxels from brick_origin (a multiple of kBrickEdge)
  /// at once; w is x-fastest. Throws std::out_of_range when misaligned.
  void SetBrick(const Eigen::Vector3i& brick_origin, const Brick& w);
  /// The same, keeping the caller's array as the leaf's (no copy: a shift
  /// fills its leaving bricks over the threads and hands them over). Null
  /// throws std::invalid_argument.
  void SetBrick(const Eigen::Vector3i& brick_origin, std::unique_ptr<Brick> w);
  /// SetBrick with every weight w (the same tree), without the array.
  void SetBrickUniform(const Eigen::Vector3i& brick_origin, uint16_t w);
  /// The weight of voxel k, 0 when unknown.
  uint16_t Get(const Eigen::Vector3i& k) const;
  /// Calls fn(k, w) for every known voxel in the inclusive box [lo, hi].
  void ForEachInBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                    const std::function<void(const Eigen::Vector3i&, uint16_t)>& fn) const;
  /// Calls fn(origin, edge, w, brick) for every known leaf meeting the
  /// inclusive box [lo, hi] (it may reach beyond it): a uniform cube of
  /// `edge` voxels (a multiple of kBrickEdge, origin aligned to it) with
  /// weight w > 0 and brick == nullptr, or a kBrickEdge³ brick whose weights
  /// (x-fastest, 0: unknown) `brick` points to. Whole bricks at a time, so a
  /// caller streams blocks without a call per voxel.
  void ForEachLeafInBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                        const std::function<void(const Eigen::Vector3i& origin, int edge, uint16_t w,
                                                 const uint16_t* brick)>& fn) const;
  /// Sets every voxel of the inclusive box [lo, hi] to weight w (one call for
  /// a uniform block: far cheaper than per-voxel Set).
  void FillBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, uint16_t w);
  /// Makes every voxel of the inclusive box unknown.
  void ClearBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi);

  /// Known voxels, and nodes allocated (the memory the tree holds).
  int64_t KnownVoxels() const;
  int64_t NodeCount() const;
  bool empty() const;

 private:
  bool InSpan(const Eigen::Vector3i& k) const;
  /// The node of the brick at brick_origin (split down to it); throws
  /// std::out_of_range when misaligned or outside the span.
  Node& BrickNodeAt(const Eigen::Vector3i& brick_origin);
  std::unique_ptr<Node> root_;
  int depth_;
  int half_;
};

}  // namespace frontel::tsdf
