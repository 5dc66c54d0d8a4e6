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
