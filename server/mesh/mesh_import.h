// Triangle mesh -> sampled signed distance field (§5.11.1, §3.9). Where the thesis used
// ply2vri, this computes the grid itself: the unsigned distance exactly (closest point
// on the mesh, mesh_query.h), the sign by the generalized winding number (inside where
// |w| > 1/2) rather than by ray parity, so meshes with holes (the Stanford bunny's open
// bottom) and open meshes (the teapot) get sensible inside/outside.
#pragma once

#include <atomic>

#include "mesh/mesh_io.h"
#include "mesh/progress.h"
#include "sdf/distance_grid.h"

namespace dfm::mesh {

struct ImportOptions {
  // Samples along the longest side of the padded bounding box, [8, 512].
  int resolution = 128;
  // Padding added on every side, as a fraction of the bounding box's longest side,
  // [0, 10]; room for the field to be right around the object (dilation, blends).
  float margin_fraction = 0.1f;
  // Worker threads; 0 = std::thread::hardware_concurrency().
  unsigned threads = 0;
};

// Where an imported object goes (ImportMeshRequest's fit and scale): at most one of them
// is non-zero. `fit` > 0 scales it so its bounding box's largest side is `fit` and moves
// it to stand on y = 0, centred on x = z = 0; `scale` > 0 multiplies every coordinate.
struct Placement {
  float fit = 0.0f;
  float scale = 0.0f;
};
// Refuses both at once, negative or non-finite values, and values outside [1e-4, 1e4].
Status check_placement(const Placement& placement);
// Moves the vertices (the bounding box is that of the vertices faces use). Errors: the
// placement's, a mesh with no extent to fit.
Status place_mesh(TriangleMesh* mesh, const Placement& placement);
// Scales the grid's origin, spacing and distances; the fit's box is that of the samples
// at or below zero (the whole grid when none is). Errors: the placement's.
Status place_grid(sdf::DistanceGrid* grid, const Placement& placement);

// The grid: spacing = longest padded side / (resolution - 1), origin = the padded box's
// minimum corner, size = enough samples on each axis to cover the padded box (exactly
// `resolution` on the longest). Values are signed distances in the mesh's units,
// negative inside. `progress` (stage "importing") and `cancel` may be null; a set cancel
// flag returns kFailedPrecondition "import cancelled". Errors: check_mesh's, resolution
// or margin out of range, a mesh of zero area.
Result<sdf::DistanceGrid> grid_from_mesh(const TriangleMesh& mesh, const ImportOptions& options,
                                         const ProgressFn& progress = nullptr,
                                         const std::atomic<bool>* cancel = nullptr);

}  // namespace dfm::mesh
