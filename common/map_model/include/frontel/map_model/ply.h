#pragma once
// PLY export of Σ and Φ with PCL PointSurfel-style fields: x y z normal_x
// normal_y normal_z radius (float) plus a frontel flag (uchar, 1 = frontel),
// binary little-endian. ReadPly reads such files back (binary or ascii).

#include <string>
#include <vector>

#include "frontel/map_model/map_store.h"

namespace frontel::map {

struct PlyElement {
  Element element;
  bool frontel = false;
};

/// Writes every element of the store; throws std::runtime_error on I/O failure.
void WritePly(const MapStore& store, const std::string& path);
void WritePly(const std::vector<PlyElement>& elements, const std::string& path);

/// Reads a PLY with at least the fields above; throws std::runtime_error
/// saying what is wrong.
std::vector<PlyElement> ReadPly(const std::string& path);

}  // namespace frontel::map
