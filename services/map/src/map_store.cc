#include "frontel/map/map_store.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "frontel/common/hash.h"

namespace frontel::map {
namespace {

constexpr double kMaxRegionCoordinateM = 1.0e6;

bool AllFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

bool SameRegion(const map_region_t& a, const map_region_t& b) {
  return a.shape == b.shape && std::equal(a.min_W, a.min_W + 3, b.min_W) && std::equal(a.max_W, a.max_W + 3, b.max_W) &&
         std::equal(a.center_W, a.center_W + 3, b.center_W) && a.radius_m == b.radius_m;
}

bool BoxesOverlap(const Eigen::Vector3d& a_min, const Eigen::Vector3d& a_max, const Eigen::Vector3d& b_min,
                  const Eigen::Vector3d& b_max) {
  return (a_min.array() <= b_max.array()).all() && (b_min.array() <= a_max.array()).all();
}

}  // namespace

ClearRegion ClearRegion::Box(const Eigen::Vector3d& min_W, const Eigen::Vector3d& max_W) {
  ClearRegion r;
  r.shape = Shape::kBox;
  r.min_W = min_W;
  r.max_W = max_W;
  return r;
}

ClearRegion ClearRegion::Sphere(const Eigen::Vector3d& center_W, double radius_m) {
  ClearRegion r;
  r.shape = Shape::kSphere;
  r.center_W = center_W;
  r.radius_m = radius_m;
  return r;
}

bool ClearRegion::Contains(const Eigen::Vector3f& p_W) const {
  const Eigen::Vector3d p = p_W.cast<double>();
  if (shape == Shape::kBox) return (p.array() >= min_W.array()).all() && (p.array() < max_W.array()).all();
  return (p - center_W).squaredNorm() <= radius_m * radius_m;
}

Eigen::Vector3d ClearRegion::BoundsMin() const {
  return shape == Shape::kBox ? min_W : (center_W.array() - radius_m).matrix();
}
Eigen::Vector3d ClearRegion::BoundsMax() const {
  return shape == Shape::kBox ? max_W : (center_W.array() + radius_m).matrix();
}

ClearRegion DecodeRegion(const map_region_t& region) {
  if (region.shape == map_region_t::SHAPE_BOX) {
    if (!AllFinite(region.min_W, 3) || !AllFinite(region.max_W, 3)) throw std::invalid_argument("box region: non-finite corner");
    const Eigen::Vector3d lo(region.min_W[0], region.min_W[1], region.min_W[2]);
    const Eigen::Vector3d hi(region.max_W[0], region.max_W[1], region.max_W[2]);
    if ((lo.array() > hi.array()).any()) throw std::invalid_argument("box region: min_W above max_W");
    if (lo.cwiseAbs().maxCoeff() > kMaxRegionCoordinateM || hi.cwiseAbs().maxCoeff() > kMaxRegionCoordinateM) {
      throw std::invalid_argument("box region: corner beyond 1e6 m");
    }
    return ClearRegion::Box(lo, hi);
  }
  if (region.shape == map_region_t::SHAPE_SPHERE) {
    if (!AllFinite(region.center_W, 3) || !std::isfinite(region.radius_m)) {
      throw std::invalid_argument("sphere region: non-finite centre or radius");
    }
    const Eigen::Vector3d c(region.center_W[0], region.center_W[1], region.center_W[2]);
    if (region.radius_m < 0 || region.radius_m > kMaxRegionCoordinateM || c.cwiseAbs().maxCoeff() > kMaxRegionCoordinateM) {
      throw std::invalid_argument("sphere region: radius negative or sizes beyond 1e6 m");
    }
    return ClearRegion::Sphere(c, region.radius_m);
  }
  throw std::invalid_argument("region: unknown shape " + std::to_string(region.shape));
}

map_region_t EncodeRegion(const ClearRegion& region) {
  map_region_t m{};
  m.shape = region.shape == ClearRegion::Shape::kBox ? map_region_t::SHAPE_BOX : map_region_t::SHAPE_SPHERE;
  for (int i = 0; i < 3; ++i) {
    m.min_W[i] = region.min_W[i];
    m.max_W[i] = region.max_W[i];
    m.center_W[i] = region.center_W[i];
  }
  m.radius_m = region.radius_m;
  return m;
}

map_block_t EncodeBlock(const BlockKey& key, const Block& block, int8_t layout) {
  map_block_t m{};
  std::copy(key.begin(), key.end(), m.key);
  m.version = block.version;
  m.checksum = static_cast<int64_t>(block.checksum);
  m.num_surfels = static_cast<int32_t>(block.surfels.size());
  m.num_frontels = static_cast<int32_t>(block.frontels.size());
  if (layout == map_block_t::LAYOUT_COMPACT16 && SharesOneRadius(block.surfels, block.frontels)) {
    m.layout = map_block_t::LAYOUT_COMPACT16;
    AppendCompact16(block.surfels, block.frontels, m.data);
  } else {
    m.layout = map_block_t::LAYOUT_FLOAT32;
    AppendFloat32(block.surfels, m.data);
    AppendFloat32(block.frontels, m.data);
  }
  m.data_size = static_cast<int32_t>(m.data.size());
  return m;
}

Block DecodeBlock(const map_block_t& m) {
  if (m.num_surfels < 0 || m.num_frontels < 0 || m.data_size != static_cast<int64_t>(m.data.size())) {
    throw std::invalid_argument("block: negative counts or data_size disagrees with data");
  }
  const size_t count = static_cast<size_t>(m.num_surfels) + static_cast<size_t>(m.num_frontels);
  std::vector<Element> all = DecodeElements(m.layout, m.data.data(), m.data.size(), count);
  Block b;
  b.version = m.version;
  b.checksum = static_cast<uint64_t>(m.checksum);
  b.frontels.assign(all.begin() + m.num_surfels, all.end());
  all.resize(static_cast<size_t>(m.num_surfels));
  b.surfels = std::move(all);
  return b;
}

MapDelta DecodeDelta(const std::vector<map_delta_t>& chunks) {
  if (chunks.empty()) throw std::invalid_argument("delta: no chunks");
  const map_delta_t& first = chunks.front();
  if (first.num_chunks != static_cast<int32_t>(chunks.size())) {
    throw std::invalid_argument("delta " + std::to_string(first.delta_id) + ": " + std::to_string(chunks.size()) +
                                " chunks for num_chunks " + std::to_string(first.num_chunks));
  }
  MapDelta delta;
  delta.source = first.source;
  delta.delta_id = first.delta_id;
  for (const map_region_t& r : first.clear_regions) delta.clear_regions.push_back(DecodeRegion(r));
  std::vector<bool> seen(chunks.size(), false);
  for (const map_delta_t& c : chunks) {
    if (c.delta_id != first.delta_id || c.source != first.source || c.num_chunks != first.num_chunks ||
        c.chunk_index < 0 || c.chunk_index >= c.num_chunks || seen[static_cast<size_t>(c.chunk_index)]) {
      throw std::invalid_argument("delta " + std::to_string(first.delta_id) + ": chunks disagree or repeat");
    }
    seen[static_cast<size_t>(c.chunk_index)] = true;
    if (c.clear_regions.size() != first.clear_regions.size() ||
        !std::equal(c.clear_regions.begin(), c.clear_regions.end(), first.clear_regions.begin(), SameRegion)) {
      throw std::invalid_argument("delta " + std::to_string(first.delta_id) + ": chunks name different clear regions");
    }
    // The producer's keys and block size are not trusted: the store bins
    // every element again by its position.
    for (const map_block_t& b : c.blocks) {
      Block block = DecodeBlock(b);
      delta.surfels.insert(delta.surfels.end(), block.surfels.begin(), block.surfels.end());
      delta.frontels.insert(delta.frontels.end(), block.frontels.begin(), block.frontels.end());
    }
  }
  return delta;
}

std::vector<map_delta_t> EncodeDelta(const MapDelta& delta, double block_size_m, int8_t layout,
                                     size_t max_message_bytes, int64_t utime) {
  MapStore binning(block_size_m);
  std::map<BlockKey, Block> blocks;
  for (const Element& e : delta.surfels) blocks[binning.KeyOf(e.position_W)].surfels.push_back(e);
  for (const Element& e : delta.frontels) blocks[binning.KeyOf(e.position_W)].frontels.push_back(e);

  map_delta_t header{};
  header.utime = utime;
  header.delta_id = delta.delta_id;
  header.source = delta.source;
  header.block_size_m = static_cast<float>(block_size_m);
  for (const ClearRegion& r : delta.clear_regions) header.clear_regions.push_back(EncodeRegion(r));
  header.num_clear_regions = static_cast<int32_t>(header.clear_regions.size());

  std::vector<map_delta_t> chunks{header};
  size_t bytes = static_cast<size_t>(header.getEncodedSize());
  for (const auto& [key, block] : blocks) {
    map_block_t m = EncodeBlock(key, block, layout);
    const size_t block_bytes = static_cast<size_t>(m.getEncodedSize());
    if (!chunks.back().blocks.empty() && bytes + block_bytes > max_message_bytes) {
      chunks.push_back(header);
      bytes = static_cast<size_t>(header.getEncodedSize());
    }
    chunks.back().blocks.push_back(std::move(m));
    bytes += block_bytes;
  }
  for (size_t i = 0; i < chunks.size(); ++i) {
    chunks[i].chunk_index = static_cast<int32_t>(i);
    chunks[i].num_chunks = static_cast<int32_t>(chunks.size());
    chunks[i].num_blocks = static_cast<int32_t>(chunks[i].blocks.size());
  }
  return chunks;
}

MapStore::MapStore(double block_size_m, size_t applied_history)
    : block_size_m_(block_size_m), applied_history_(std::max<size_t>(applied_history, 1)) {
  // Keys of elements within 1e4 m must fit in int32.
  if (!(block_size_m >= 1e-3) || !std::isfinite(block_size_m)) throw std::invalid_argument("block size must be >= 1 mm");
}

BlockKey MapStore::KeyOf(const Eigen::Vector3f& p_W) const {
  BlockKey key;
  for (int i = 0; i < 3; ++i) key[i] = static_cast<int32_t>(std::floor(static_cast<double>(p_W[i]) / block_size_m_));
  return key;
}

const Block* MapStore::Find(const BlockKey& key) const {
  const auto it = blocks_.find(key);
  return it == blocks_.end() ? nullptr : &it->second;
}

std::optional<int64_t> MapStore::AppliedVersion(const std::string& source, int64_t delta_id) const {
  const auto it = applied_index_.find({source, delta_id});
  if (it == applied_index_.end()) return std::nullopt;
  return it->second;
}

MapStore::ApplyResult MapStore::Apply(const MapDelta& delta) {
  // Everything is checked before anything changes: a bad delta leaves the map as it was.
  for (const auto* part : {&delta.surfels, &delta.frontels}) {
    for (size_t i = 0; i < part->size(); ++i) {
      const std::string why = ValidateElement((*part)[i]);
      if (!why.empty()) {
        throw std::invalid_argument("delta " + std::to_string(delta.delta_id) + ": " +
                                    (part == &delta.surfels ? "surfel " : "frontel ") + std::to_string(i) + ": " + why);
      }
    }
  }
  for (const ClearRegion& r : delta.clear_regions) DecodeRegion(EncodeRegion(r));  // same checks as the wire

  ApplyResult result;
  if (const auto version = AppliedVersion(delta.source, delta.delta_id)) {
    result.version = *version;
    return result;
  }
  const int64_t new_version = version_ + 1;
  std::set<BlockKey> changed;

  for (const ClearRegion& region : delta.clear_regions) {
    const Eigen::Vector3d lo = region.BoundsMin(), hi = region.BoundsMax();
    for (auto& [key, block] : blocks_) {
      if (block.empty()) continue;
      const Eigen::Vector3d block_lo = Eigen::Vector3d(key[0], key[1], key[2]) * block_size_m_;
      const Eigen::Vector3d block_hi = block_lo.array() + block_size_m_;
      if (!BoxesOverlap(lo, hi, block_lo, block_hi)) continue;
      const size_t before = block.size();
      auto inside = [&region](const Element& e) { return region.Contains(e.position_W); };
      std::erase_if(block.surfels, inside);
      std::erase_if(block.frontels, inside);
      if (block.size() != before) changed.insert(key);
    }
  }
  for (const Element& e : delta.surfels) {
    const BlockKey key = KeyOf(e.position_W);
    blocks_[key].surfels.push_back(e);
    changed.insert(key);
  }
  for (const Element& e : delta.frontels) {
    const BlockKey key = KeyOf(e.position_W);
    blocks_[key].frontels.push_back(e);
    changed.insert(key);
  }
  for (const BlockKey& key : changed) {
    Block& block = blocks_[key];
    block.version = new_version;
    block.checksum = ElementsChecksum(block.surfels, block.frontels);
  }
  version_ = new_version;
  applied_.push_back({delta.source, delta.delta_id, new_version});
  applied_index_[{delta.source, delta.delta_id}] = new_version;
  while (applied_.size() > applied_history_) {
    applied_index_.erase({applied_.front().source, applied_.front().delta_id});
    applied_.pop_front();
  }
  result.applied = true;
  result.version = new_version;
  result.changed_blocks.assign(changed.begin(), changed.end());
  return result;
}

std::vector<BlockKey> MapStore::ChangedSince(int64_t version) const {
  std::vector<BlockKey> keys;
  for (const auto& [key, block] : blocks_) {
    if (block.version > version) keys.push_back(key);
  }
  return keys;
}

uint64_t DigestHash(const std::map<BlockKey, Block>& blocks) {
  uint64_t hash = kFnv1a64Offset;
  for (const auto& [key, block] : blocks) {
    if (block.empty()) continue;
    hash = Fnv1a64(key.data(), sizeof(int32_t) * key.size(), hash);
    hash = Fnv1a64(&block.version, sizeof(block.version), hash);
    hash = Fnv1a64(&block.checksum, sizeof(block.checksum), hash);
  }
  return hash;
}

MapCounts MapStore::Counts() const {
  MapCounts c;
  for (const auto& [key, block] : blocks_) {
    if (block.empty()) continue;
    ++c.blocks;
    c.surfels += static_cast<int64_t>(block.surfels.size());
    c.frontels += static_cast<int64_t>(block.frontels.size());
  }
  c.bytes = (c.surfels + c.frontels) * static_cast<int64_t>(sizeof(Element));
  return c;
}

void MapStore::Restore(int64_t version, std::map<BlockKey, Block> blocks, std::deque<AppliedDelta> applied) {
  for (const auto& [key, block] : blocks) {
    if (block.version < 0 || block.version > version) throw std::invalid_argument("block version beyond the map version");
    if (block.checksum != ElementsChecksum(block.surfels, block.frontels)) {
      throw std::invalid_argument("block checksum does not match its elements");
    }
    for (const auto* part : {&block.surfels, &block.frontels}) {
      for (const Element& e : *part) {
        if (KeyOf(e.position_W) != key) throw std::invalid_argument("element outside its block");
      }
    }
  }
  version_ = version;
  blocks_ = std::move(blocks);
  applied_ = std::move(applied);
  applied_index_.clear();
  for (const AppliedDelta& a : applied_) applied_index_[{a.source, a.delta_id}] = a.version;
}

}  // namespace frontel::map
