// Dual contouring (Ju, Losasso, Schaefer and Warren 2002) of a sampled distance field:
// the preview exporter. A vertex per piece of surface in a grid cell (one per
// marching-cubes patch, as in Nielsen's dual marching cubes, so the mesh stays manifold
// where a cell holds two pieces), placed by a quadric error function built from the
// surface's crossings of the cell's edges and the field's normals there: flat faces
// meeting at an edge or corner put the vertex on the edge or corner — the sharp
// features CGAL's Delaunay refinement rounds off (Fig. 5.26). One quad per crossed grid
// edge joins the four cells around it. Internal to the mesh layer (export_mesh's
// kPreview).
#pragma once

#include <atomic>
#include <functional>

#include "mesh/clipped_field.h"
#include "mesh/mesh_io.h"

namespace dfm::mesh {

struct DualContourGrid {
  glm::ivec3 size{0};  // samples per axis
  glm::vec3 origin{0.0f};
  float spacing = 0.0f;
};

// The grid dual contouring samples for a box: `resolution` samples along the longest
// side, the same spacing on the others (covering the box; the last samples may lie just
// beyond it, where the clipped field is positive anyway).
DualContourGrid dual_contour_grid(glm::vec3 box_min, glm::vec3 box_max, int resolution);

// Contours the zero set of `field` (which must be positive on and beyond the box's
// surface, as a clipped field is) on `grid`. `progress` gets fractions in [0, 1] and
// may be null; a set `cancel` returns kFailedPrecondition "export cancelled".
// Faces are oriented outward (normals toward positive field).
Result<TriangleMesh> dual_contour(const ClippedField& field, const DualContourGrid& grid,
                                  const std::function<void(float)>& progress,
                                  const std::atomic<bool>* cancel);

}  // namespace dfm::mesh
