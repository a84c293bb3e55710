#include "frontel/tsdf/empty_octree.h"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>

namespace frontel::tsdf {

// A node is uniform (every voxel of its cube has weight w; 0 is unknown), or
// split into eight children, or, at the brick level (kBrickEdge³ voxels), a
// dense brick of weights: the volume streams whole blocks in one call.
struct EmptyOctree::Node {
  uint16_t w = 0;
  std::unique_ptr<std::array<Node, 8>> children;
  std::unique_ptr<std::array<uint16_t, EmptyOctree::kBrickVoxels>> brick;
};

namespace internal_octree {

using Node = EmptyOctree::Node;
constexpr int kBrick = EmptyOctree::kBrickEdge;

int BrickIndex(const Eigen::Vector3i& local) { return (local.z() * kBrick + local.y()) * kBrick + local.x(); }

Eigen::Vector3i ChildOrigin(const Eigen::Vector3i& origin, int half, int i) {
  return origin + Eigen::Vector3i((i & 1) * half, ((i >> 1) & 1) * half, ((i >> 2) & 1) * half);
}

void MakeUniform(Node& node, uint16_t w) {
  node.children.reset();
  node.brick.reset();
  node.w = w;
}

bool Uniform(const EmptyOctree::Brick& w) {
  return std::all_of(w.begin(), w.end(), [&](uint16_t x) { return x == w[0]; });
}

void TryCollapse(Node& node) {
  if (node.brick) {
    if (Uniform(*node.brick)) MakeUniform(node, (*node.brick)[0]);
    return;
  }
  if (!node.children) return;
  const auto& c = *node.children;
  const uint16_t w = c[0].w;
  for (const auto& child : c)
    if (child.children || child.brick || child.w != w) return;
  MakeUniform(node, w);
}

bool Disjoint(const Eigen::Vector3i& origin, int size, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) {
  const Eigen::Vector3i top = origin + Eigen::Vector3i::Constant(size - 1);
  return (top.array() < lo.array()).any() || (origin.array() > hi.array()).any();
}

bool Covers(const Eigen::Vector3i& origin, int size, const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) {
  const Eigen::Vector3i top = origin + Eigen::Vector3i::Constant(size - 1);
  return (origin.array() >= lo.array()).all() && (top.array() <= hi.array()).all();
}

// Sets every voxel of node's cube (origin, size) within [lo, hi] to w.
void Fill(Node& node, const Eigen::Vector3i& origin, int size, const Eigen::Vector3i& lo,
          const Eigen::Vector3i& hi, uint16_t w) {
  if (Disjoint(origin, size, lo, hi)) return;
  if (Covers(origin, size, lo, hi)) return MakeUniform(node, w);
  if (size == kBrick) {
    if (!node.brick) {
      if (node.w == w) return;
      node.brick = std::make_unique<std::array<uint16_t, EmptyOctree::kBrickVoxels>>();
      node.brick->fill(node.w);
    }
    const Eigen::Vector3i a = origin.cwiseMax(lo) - origin,
                          b = (origin + Eigen::Vector3i::Constant(size - 1)).cwiseMin(hi) - origin;
    for (int z = a.z(); z <= b.z(); ++z)
      for (int y = a.y(); y <= b.y(); ++y)
        for (int x = a.x(); x <= b.x(); ++x) (*node.brick)[BrickIndex({x, y, z})] = w;
    return TryCollapse(node);
  }
  if (!node.children) {
    if (node.w == w) return;
    node.children = std::make_unique<std::array<Node, 8>>();
    for (auto& child : *node.children) child.w = node.w;
  }
  const int half = size / 2;
  for (int i = 0; i < 8; ++i) Fill((*node.children)[i], ChildOrigin(origin, half, i), half, lo, hi, w);
  TryCollapse(node);
}

// Descends to the brick-level node holding brick_origin, splitting uniform
// nodes on the way.
Node& BrickNode(Node& root, Eigen::Vector3i origin, int size, const Eigen::Vector3i& brick_origin) {
  Node* node = &root;
  while (size > kBrick) {
    if (!node->children) {
      node->children = std::make_unique<std::array<Node, 8>>();
      for (auto& child : *node->children) child.w = node->w;
    }
    const int half = size / 2;
    const Eigen::Vector3i local = brick_origin - origin;
    const int i = (local.x() >= half ? 1 : 0) | (local.y() >= half ? 2 : 0) | (local.z() >= half ? 4 : 0);
    origin = ChildOrigin(origin, half, i);
    node = &(*node->children)[i];
    size = half;
  }
  return *node;
}

template <class Fn>
void Visit(const Node& node, const Eigen::Vector3i& origin, int size, const Eigen::Vector3i& lo,
           const Eigen::Vector3i& hi, const Fn& fn) {
  if (Disjoint(origin, size, lo, hi)) return;
  if (node.children) {
    const int half = size / 2;
    for (int i = 0; i < 8; ++i) Visit((*node.children)[i], ChildOrigin(origin, half, i), half, lo, hi, fn);
    return;
  }
  if (!node.brick && node.w == 0) return;
  const Eigen::Vector3i a = origin.cwiseMax(lo),
                        b = (origin + Eigen::Vector3i::Constant(size - 1)).cwiseMin(hi);
  for (int z = a.z(); z <= b.z(); ++z)
    for (int y = a.y(); y <= b.y(); ++y)
      for (int x = a.x(); x <= b.x(); ++x) {
        const uint16_t w = node.brick ? (*node.brick)[BrickIndex(Eigen::Vector3i(x, y, z) - origin)] : node.w;
        if (w) fn(Eigen::Vector3i(x, y, z), w);
      }
}

template <class Fn>
void VisitLeaves(const Node& node, const Eigen::Vector3i& origin, int size, const Eigen::Vector3i& lo,
                 const Eigen::Vector3i& hi, const Fn& fn) {
  if (Disjoint(origin, size, lo, hi)) return;
  if (node.children) {
    const int half = size / 2;
    for (int i = 0; i < 8; ++i)
      VisitLeaves((*node.children)[i], ChildOrigin(origin, half, i), half, lo, hi, fn);
    return;
  }
  if (node.brick) return fn(origin, size, uint16_t{0}, node.brick->data());
  if (node.w) fn(origin, size, node.w, static_cast<const uint16_t*>(nullptr));
}

void Count(const Node& node, int64_t volume, int64_t& known, int64_t& nodes) {
  ++nodes;
  if (node.brick) {
    known += std::count_if(node.brick->begin(), node.brick->end(), [](uint16_t w) { return w > 0; });
    return;
  }
  if (!node.children) {
    if (node.w) known += volume;
    return;
  }
  for (const auto& child : *node.children) Count(child, volume / 8, known, nodes);
}

}  // namespace internal_octree

EmptyOctree::EmptyOctree(int depth) : root_(std::make_unique<Node>()), depth_(depth) {
  if (depth < 4 || depth > 20) throw std::invalid_argument("EmptyOctree: depth must be in [4, 20]");
  half_ = 1 << (depth - 1);
}
EmptyOctree::~EmptyOctree() = default;
EmptyOctree::EmptyOctree(EmptyOctree&&) noexcept = default;
EmptyOctree& EmptyOctree::operator=(EmptyOctree&&) noexcept = default;

bool EmptyOctree::InSpan(const Eigen::Vector3i& k) const {
  return (k.array() >= -half_).all() && (k.array() < half_).all();
}

void EmptyOctree::Set(const Eigen::Vector3i& k, uint16_t w) {
  if (!InSpan(k)) throw std::out_of_range("EmptyOctree::Set: voxel outside the octree's span");
  internal_octree::Fill(*root_, Eigen::Vector3i::Constant(-half_), 2 * half_, k, k, w);
}

void EmptyOctree::SetBrick(const Eigen::Vector3i& brick_origin, const Brick& w) {
  if (internal_octree::Uniform(w)) {
    SetBrickUniform(brick_origin, w[0]);
    return;
  }
  Node& node = BrickNodeAt(brick_origin);
  node.children.reset();
  if (!node.brick) node.brick = std::make_unique<Brick>();
  *node.brick = w;
}

void EmptyOctree::SetBrick(const Eigen::Vector3i& brick_origin, std::unique_ptr<Brick> w) {
  if (!w) throw std::invalid_argument("EmptyOctree::SetBrick: no brick");
  if (internal_octree::Uniform(*w)) {
    SetBrickUniform(brick_origin, (*w)[0]);
    return;
  }
  Node& node = BrickNodeAt(brick_origin);
  node.children.reset();
  node.brick = std::move(w);
}

void EmptyOctree::SetBrickUniform(const Eigen::Vector3i& brick_origin, uint16_t w) {
  internal_octree::MakeUniform(BrickNodeAt(brick_origin), w);
}

EmptyOctree::Node& EmptyOctree::BrickNodeAt(const Eigen::Vector3i& brick_origin) {
  if ((brick_origin.array() + half_).unaryExpr([](int v) { return v % kBrickEdge; }).any() ||
      !InSpan(brick_origin) || !InSpan(brick_origin + Eigen::Vector3i::Constant(kBrickEdge - 1)))
    throw std::out_of_range("EmptyOctree::SetBrick: brick not aligned or outside the span");
  return internal_octree::BrickNode(*root_, Eigen::Vector3i::Constant(-half_), 2 * half_, brick_origin);
}

uint16_t EmptyOctree::Get(const Eigen::Vector3i& k) const {
  if (!InSpan(k)) return 0;
  const Node* node = root_.get();
  Eigen::Vector3i local = k + Eigen::Vector3i::Constant(half_);
  int half = half_;
  while (node->children) {
    const int i = (local.x() >= half ? 1 : 0) | (local.y() >= half ? 2 : 0) | (local.z() >= half ? 4 : 0);
    local -= Eigen::Vector3i((i & 1) * half, ((i >> 1) & 1) * half, ((i >> 2) & 1) * half);
    node = &(*node->children)[i];
    half /= 2;
  }
  return node->brick ? (*node->brick)[internal_octree::BrickIndex(local)] : node->w;
}

void EmptyOctree::ForEachInBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
                               const std::function<void(const Eigen::Vector3i&, uint16_t)>& fn) const {
  internal_octree::Visit(*root_, Eigen::Vector3i::Constant(-half_), 2 * half_, lo, hi, fn);
}

void EmptyOctree::ForEachLeafInBox(
    const Eigen::Vector3i& lo, const Eigen::Vector3i& hi,
    const std::function<void(const Eigen::Vector3i&, int, uint16_t, const uint16_t*)>& fn) const {
  internal_octree::VisitLeaves(*root_, Eigen::Vector3i::Constant(-half_), 2 * half_, lo, hi, fn);
}

void EmptyOctree::FillBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi, uint16_t w) {
  if (!InSpan(lo) || !InSpan(hi))
    throw std::out_of_range("EmptyOctree::FillBox: box outside the octree's span");
  internal_octree::Fill(*root_, Eigen::Vector3i::Constant(-half_), 2 * half_, lo, hi, w);
}

void EmptyOctree::ClearBox(const Eigen::Vector3i& lo, const Eigen::Vector3i& hi) {
  internal_octree::Fill(*root_, Eigen::Vector3i::Constant(-half_), 2 * half_, lo.cwiseMax(-half_),
                        hi.cwiseMin(half_ - 1), 0);
}

int64_t EmptyOctree::KnownVoxels() const {
  int64_t known = 0, nodes = 0;
  internal_octree::Count(*root_, int64_t{1} << (3 * depth_), known, nodes);
  return known;
}

int64_t EmptyOctree::NodeCount() const {
  int64_t known = 0, nodes = 0;
  internal_octree::Count(*root_, 1, known, nodes);
  return nodes;
}

bool EmptyOctree::empty() const { return !root_->children && !root_->brick && root_->w == 0; }

}  // namespace frontel::tsdf
