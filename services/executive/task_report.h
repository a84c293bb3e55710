#pragma once
// The task's own report (paper Sec. IV): renders of the surfel/frontel map
// after each view (Fig. 6, 8) and of each view's predicted o_ij (Fig. 10),
// the unknown-voxel curve (Fig. 7) and the per-iteration phase table
// (Table II), written as report.json and a readable report.md beside its
// PNGs. The reconstruction figures (Table III) are frontel-eval's.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "frontel/map/sync_client.h"
#include "services/executive/task_config.h"
#include "services/executive/task_progress.h"

namespace frontel::executive {

/// Renders Σ (grey, shaded) and the frontels around the POIs (orange) from
/// a fixed camera above and in front of the POIs, the same for every view so
/// the renders compare.
void RenderMapPng(const map::SyncClient::ReplicaBlocks& blocks, const std::vector<TaskPoi>& pois, int width,
                  int height, const std::string& file);

/// The o_ij image (eq. 7) of a view as the scorer renders it, as a colour PNG
/// (surfels blue, frontels red to yellow, like the paper's Fig. 10).
void RenderViewPng(const map::SyncClient::ReplicaBlocks& blocks, const PinholeCamera& camera,
                   const Eigen::Isometry3d& X_WC, const Eigen::Vector3d& volume_center_W, double volume_size_m,
                   const std::string& file);

/// report.json, report.md and unknown_voxels.png in `folder`.
void WriteReport(const TaskProgress& progress, const TaskSpec& task, const std::string& folder);

}  // namespace frontel::executive
