// Triangle meshes from the scene's distance field (§5.11.2). Two ways:
//  - kDelaunay: CGAL's Mesh_3 Delaunay refinement with the field as the oracle — the
//    thesis's method, good on curved surfaces, with every disjoint object seeded so
//    none is lost (Fig. 5.25);
//  - kPreview: dual contouring of the field sampled on a grid (Ju et al. 2002), fast and
//    sharp on the edges where Delaunay refinement is poor (Fig. 5.26).
// The field is intersected with the export box, so an object the box cuts comes out
// closed along the cut. Every result carries a quality report.
#pragma once

#include <atomic>

#include "mesh/mesh_io.h"
#include "mesh/progress.h"
#include "sdf/program.h"

namespace dfm::mesh {

enum class ExportMode {
  kDelaunay,
  kPreview,
};

struct ExportOptions {
  glm::vec3 box_min{-1.0f};  // the region to mesh (world units); min < max on every axis
  glm::vec3 box_max{1.0f};
  // Delaunay criteria (CGAL Mesh_criteria_3). facet_angle: lower bound on facet angles
  // in degrees, (0, 30] (refinement is only guaranteed to end up to 30).
  double facet_angle = 30.0;
  // Upper bound on the radius of the facets' surface Delaunay balls; 0 = box diagonal / 50.
  double facet_size = 0.0;
  // Upper bound on the distance between a facet's circumcentre and the centre of its
  // surface Delaunay ball (how far facets stray from the surface); 0 = box diagonal / 1000.
  double facet_distance = 0.0;
  ExportMode mode = ExportMode::kDelaunay;
  // kPreview: samples along the box's longest side, [8, 512].
  int preview_resolution = 128;
};

struct ExportReport {
  size_t vertices = 0;
  size_t faces = 0;
  size_t components = 0;   // connected components (faces joined through shared vertices)
  bool closed = false;     // every edge has exactly two faces
  bool manifold = false;   // no edge with more than two faces, every vertex one fan
  bool oriented = false;   // every edge with two faces is used once in each direction
  bool self_intersecting = false;  // CGAL PMP: some two faces intersect improperly
  double volume = 0.0;     // signed; > 0 for a closed mesh oriented outward
  // Largest |field| at the vertices and at the face centroids (world units); the field
  // is the scene's, clipped by the export box when the report comes with an export.
  double max_vertex_error = 0.0;
  double max_face_center_error = 0.0;
  double seconds = 0.0;    // wall time of the export (or of the report alone)
};

struct ExportResult {
  TriangleMesh mesh;
  ExportReport report;
};

// Meshes the zero set of `program` inside the box. `progress` and `cancel` may be null;
// stages are "sampling", "meshing", "checking". The cancel flag is polled between
// sampling batches and Mesh_3 refinement steps; once set, the export returns
// kFailedPrecondition "export cancelled" (promptly; mesh_export_test allows seconds
// under load).
// Errors: bad options (named), a malformed program, a field without surface in the box.
Result<ExportResult> export_mesh(const sdf::Program& program, const ExportOptions& options,
                                 const ProgressFn& progress = nullptr,
                                 const std::atomic<bool>* cancel = nullptr);

// The report for any mesh against the field of `program` (seconds = the report's own
// time; the field errors are NaN when `program` is malformed). The topology part (closed, manifold, oriented, components) needs no field.
ExportReport quality_report(const TriangleMesh& mesh, const sdf::Program& program);
// The same, with the field clipped by the box [box_min, box_max] as export_mesh does.
ExportReport quality_report(const TriangleMesh& mesh, const sdf::Program& program,
                            glm::vec3 box_min, glm::vec3 box_max);

// Topology only: the report's vertex, face, component, closed, manifold, oriented and
// volume fields (no field, no self-intersection test).
ExportReport topology_report(const TriangleMesh& mesh);

}  // namespace dfm::mesh
