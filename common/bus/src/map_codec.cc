#include "frontel/bus/map_codec.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "frontel/map_model/compact16_fold.h"

namespace frontel::map {

static_assert(kLayoutFloat32 == map_block_t::LAYOUT_FLOAT32 && kLayoutCompact16 == map_block_t::LAYOUT_COMPACT16,
              "the map model's element layouts are map_block_t's");

namespace {

bool SameRegion(const map_region_t& a, const map_region_t& b) {
  return a.shape == b.shape && std::equal(a.min_W, a.min_W + 3, b.min_W) && std::equal(a.max_W, a.max_W + 3, b.max_W) &&
         std::equal(a.center_W, a.center_W + 3, b.center_W) && a.radius_m == b.radius_m;
}

// A block's coordinates are negative on the axes where its index is.
AxisSigns SignsOf(const BlockKey& key) { return {key[0] < 0, key[1] < 0, key[2] < 0}; }

}  // namespace

ClearRegion DecodeRegion(const map_region_t& region) {
  ClearRegion out;
  if (region.shape == map_region_t::SHAPE_BOX) {
    out = ClearRegion::Box(Eigen::Vector3d(region.min_W[0], region.min_W[1], region.min_W[2]),
                           Eigen::Vector3d(region.max_W[0], region.max_W[1], region.max_W[2]));
  } else if (region.shape == map_region_t::SHAPE_SPHERE) {
    out = ClearRegion::Sphere(Eigen::Vector3d(region.center_W[0], region.center_W[1], region.center_W[2]),
                              region.radius_m);
  } else {
    throw std::invalid_argument("region: unknown shape " + std::to_string(region.shape));
  }
  const std::string why = ValidateRegion(out);
  if (!why.empty()) throw std::invalid_argument(why);
  return out;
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
    AppendCompact16(SignsOf(key), block.surfels, block.frontels, m.data);
  } else {
    m.layout = map_block_t::LAYOUT_FLOAT32;
    AppendFloat32(block.surfels, m.data);
    AppendFloat32(block.frontels, m.data);
  }
  m.data_size = static_cast<int32_t>(m.data.size());
  return m;
}

size_t EncodedBlockSize(const BlockKey& key, const Block& block, int8_t layout) {
  static const size_t kFixed = static_cast<size_t>(map_block_t{}.getEncodedSize());  // no data
  if (layout == map_block_t::LAYOUT_COMPACT16 && SharesOneRadius(block.surfels, block.frontels)) {
    return kFixed + Compact16Bytes(SignsOf(key), block.surfels, block.frontels);
  }
  return kFixed + EncodedBytes(map_block_t::LAYOUT_FLOAT32, block.size());
}

Block DecodeBlock(const map_block_t& m) {
  if (m.num_surfels < 0 || m.num_frontels < 0 || m.data_size != static_cast<int64_t>(m.data.size())) {
    throw std::invalid_argument("block: negative counts or data_size disagrees with data");
  }
  const size_t count = static_cast<size_t>(m.num_surfels) + static_cast<size_t>(m.num_frontels);
  const AxisSigns negative = SignsOf({m.key[0], m.key[1], m.key[2]});
  std::vector<Element> all = DecodeElements(m.layout, m.data.data(), m.data.size(), count, negative);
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
    // Edits name their block: ValidateDelta checks each element lies in it.
    for (const map_block_edit_t& e : c.edits) delta.edits.push_back(DecodeEdit(e));
  }
  return delta;
}

map_block_edit_t EncodeEdit(const BlockEdit& edit, int8_t layout) {
  map_block_edit_t m{};
  m.kind = edit.kind == BlockEdit::Kind::kFull ? map_block_edit_t::EDIT_FULL : map_block_edit_t::EDIT_DIFF;
  m.base_checksum = static_cast<int64_t>(edit.base_checksum);
  m.num_removed_surfels = static_cast<int32_t>(edit.removed_surfels.size());
  m.num_removed_frontels = static_cast<int32_t>(edit.removed_frontels.size());
  for (const auto* part : {&edit.removed_surfels, &edit.removed_frontels}) {
    for (const Eigen::Vector3f& p : *part) m.removed_W.push_back({p.x(), p.y(), p.z()});
  }
  m.num_removed = static_cast<int32_t>(m.removed_W.size());
  Block elements;
  elements.checksum = edit.checksum;
  elements.surfels = edit.surfels;
  elements.frontels = edit.frontels;
  m.block = EncodeBlock(edit.key, elements, layout);
  return m;
}

BlockEdit DecodeEdit(const map_block_edit_t& m) {
  BlockEdit edit;
  if (m.kind == map_block_edit_t::EDIT_FULL) {
    edit.kind = BlockEdit::Kind::kFull;
  } else if (m.kind == map_block_edit_t::EDIT_DIFF) {
    edit.kind = BlockEdit::Kind::kDiff;
  } else {
    throw std::invalid_argument("block edit: unknown kind " + std::to_string(m.kind));
  }
  if (m.num_removed_surfels < 0 || m.num_removed_frontels < 0 ||
      static_cast<int64_t>(m.num_removed_surfels) + m.num_removed_frontels != m.num_removed ||
      m.num_removed != static_cast<int64_t>(m.removed_W.size())) {
    throw std::invalid_argument("block edit: removed counts disagree with removed_W");
  }
  for (int32_t i = 0; i < m.num_removed; ++i) {
    const auto& p = m.removed_W[static_cast<size_t>(i)];
    if (p.size() != 3) throw std::invalid_argument("block edit: a removed position without 3 coordinates");
    (i < m.num_removed_surfels ? edit.removed_surfels : edit.removed_frontels).emplace_back(p[0], p[1], p[2]);
  }
  edit.base_checksum = static_cast<uint64_t>(m.base_checksum);
  edit.key = {m.block.key[0], m.block.key[1], m.block.key[2]};
  Block block = DecodeBlock(m.block);
  edit.checksum = block.checksum;
  edit.surfels = std::move(block.surfels);
  edit.frontels = std::move(block.frontels);
  return edit;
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
  ChunkPacker packer(max_message_bytes, static_cast<size_t>(header.getEncodedSize()));
  for (const auto& [key, block] : blocks) {
    map_block_t m = EncodeBlock(key, block, layout);
    if (packer.StartsNewMessage(static_cast<size_t>(m.getEncodedSize()))) chunks.push_back(header);
    chunks.back().blocks.push_back(std::move(m));
  }
  for (const BlockEdit& edit : delta.edits) {
    map_block_edit_t m = EncodeEdit(edit, layout);
    if (packer.StartsNewMessage(static_cast<size_t>(m.getEncodedSize()))) chunks.push_back(header);
    chunks.back().edits.push_back(std::move(m));
  }
  for (size_t i = 0; i < chunks.size(); ++i) {
    chunks[i].chunk_index = static_cast<int32_t>(i);
    chunks[i].num_chunks = static_cast<int32_t>(chunks.size());
    chunks[i].num_blocks = static_cast<int32_t>(chunks[i].blocks.size());
    chunks[i].num_edits = static_cast<int32_t>(chunks[i].edits.size());
  }
  return chunks;
}

}  // namespace frontel::map
