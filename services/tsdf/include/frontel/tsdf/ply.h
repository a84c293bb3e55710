#pragma once
// Σ and Φ as PLY files (frontel-tsdf fuse). Datasets are read with
// common's reader (frontel/common/dataset.h: Open3D and TUM layouts).

#include <string>
#include <vector>

#include "frontel/map_model/element_codec.h"

namespace frontel::tsdf {

/// Writes elements as a binary little-endian PLY: x y z nx ny nz radius
/// (float32, world frame, m). Throws std::runtime_error if it cannot write.
void WritePly(const std::string& path, const std::vector<map::Element>& elements);

}  // namespace frontel::tsdf
