#pragma once
// The task report (paper Sec. IV): evaluation of the map against the
// simulator's ground truth (completeness and Q_t, Table III), renders of the
// surfel/frontel map after each view (Fig. 6, 8), the unknown-voxel curve
// (Fig. 7) and the per-iteration phase table (Table II), written as
// report.json and a readable report.md beside its PNGs.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "frontel/map/sync_client.h"
#include "services/executive/task_config.h"
#include "services/executive/task_progress.h"

namespace frontel::executive {

struct MapEvaluation {
  double completeness = 0;  ///< fraction of true points with an acquired point within the distance
  double mean_quality = 0;  ///< mean over true points of Q_t (acquired points within the distance)
};

/// Q_t of every true point (the scene's surface samples inside the POIs):
/// the acquired points (the map's surfels) within the distance.
std::vector<int64_t> PointQualities(const map::SyncClient::ReplicaBlocks& blocks,
                                    const std::vector<Eigen::Vector3d>& ground_truth_W, double distance_m);

/// Completeness (the fraction with Q_t > 0) and mean Q_t, over all the points
/// or only those indexed by `only`.
MapEvaluation Summarise(const std::vector<int64_t>& qualities, const std::vector<int>* only = nullptr);

/// Indices of the true points with an acquired point (surfel) within the distance.
std::vector<int> SeenPoints(const map::SyncClient::ReplicaBlocks& blocks,
                            const std::vector<Eigen::Vector3d>& ground_truth_W, double distance_m);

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
