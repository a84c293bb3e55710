#pragma once
// Level of detail for far cells (issue 18 item 2): an approximation, off by
// default (CpuSplatter::ScoreOptions::lod_distance_m = 0). The disks of a
// cell are merged per bucket (same kind, same cube of merge_m, same signed
// dominant axis of the normal) into one disk: centre the mean of the
// centres, normal the normalised sum of the normals, radius the largest
// |p_i - c| + r_i (the merged disk covers each member's centre and reaches
// as far as the farthest member). A bucket of one keeps its disk. The
// splatter draws a cell's merged disks instead of its own when the cell's
// bounding sphere lies wholly farther than lod_distance_m: far disks are a
// few pixels wide, so merging a 2x2 patch of them into one cuts the per-disk
// work about 4x while the patch's pixels change only at its rim.
// bench_scorer measures the gain difference against the exact path.

#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// Fills block->lod_disks, lod_radius_m and lod_max_disk_radius_m from its
/// disks (block->center_W must be set: ComputeBounds first). merge_m: the
/// bucket edge, m (> 0 and finite, else std::invalid_argument naming it).
void BuildLevelOfDetail(DiskBlock* block, double merge_m);

}  // namespace frontel::scorer
