#pragma once
// Checks and small edits on triangle meshes (scene.h): the properties the
// renderer, the scene generator and the ground truth rely on.

#include <Eigen/Geometry>
#include <vector>

#include "frontel/sim_world/scene.h"

namespace frontel::sim {

/// Signed volume enclosed by the mesh, m³: > 0 when a closed mesh is wound
/// counter-clockwise seen from outside (outward normals).
double SignedVolume(const Mesh& mesh);

/// Number of edges (undirected, by vertex index) not used by exactly two
/// triangles; 0 for a closed 2-manifold (watertight) mesh.
int CountNonManifoldEdges(const Mesh& mesh);

/// Number of directed edges used twice in the same direction: 0 when the
/// winding is consistent across every shared edge.
int CountInconsistentEdges(const Mesh& mesh);

/// Appends `part` to `mesh` (indices shifted; vertices not merged).
void Append(Mesh& mesh, const Mesh& part);

/// The mesh with every vertex mapped by X_AB (vertices in B -> A).
Mesh Transformed(const Mesh& mesh, const Eigen::Isometry3d& X_AB);

/// The mesh with every vertex scaled per axis about its frame's origin; a
/// negative determinant flips the triangles so the winding stays outward.
Mesh Scaled(const Mesh& mesh, const Eigen::Vector3d& scale);

/// Axis-aligned bounds of the vertices (empty box for an empty mesh).
Eigen::AlignedBox3d Bounds(const Mesh& mesh);

/// Splits a mesh into its connected components (triangles sharing vertex
/// indices); used to build compound collision shapes.
std::vector<Mesh> ConnectedComponents(const Mesh& mesh);

/// Total surface area, m².
double SurfaceArea(const Mesh& mesh);

}  // namespace frontel::sim
