// Geometric queries against a triangle mesh: exact unsigned distance and closest point,
// and the generalized winding number (Jacobson et al. 2013), exact or by the
// hierarchical approximation of Barill et al. 2018 ("Fast winding numbers for soups and
// clouds"), over one bounding-volume hierarchy. The importer's engine (mesh_import.h);
// tests use it to measure meshes against each other.
#pragma once

#include <cstdint>
#include <memory>

#include "mesh/mesh_io.h"

namespace dfm::mesh {

class MeshQuery {
 public:
  // Indexes `mesh` (copied; the query does not refer to it afterwards). Faces of zero
  // area are left out: they add nothing to a winding number, and their points lie on
  // the edges of neighbouring faces in any mesh that is not itself degenerate there. Errors: check_mesh's, and a mesh
  // whose faces all have zero area.
  static Result<MeshQuery> build(const TriangleMesh& mesh);

  MeshQuery(MeshQuery&&) noexcept;
  MeshQuery& operator=(MeshQuery&&) noexcept;
  ~MeshQuery();

  // Faces kept (non-degenerate) and their total area.
  size_t face_count() const;
  double area() const;

  // A hint for distance queries: the face found by an earlier query near this one.
  // Passing the previous answer for a neighbouring point starts the search with a tight
  // bound (the answer is exact either way).
  struct Hint {
    int64_t face = -1;  // -1: none
  };

  // Euclidean distance from p to the nearest point of the mesh; `hint` (optional) is
  // read and then updated to the face that was nearest. Thread-safe (const).
  double distance(glm::dvec3 p, Hint* hint = nullptr) const;
  glm::dvec3 closest_point(glm::dvec3 p, Hint* hint = nullptr) const;

  // Generalized winding number at p: the solid angle the mesh subtends at p over 4 pi
  // (1 inside a closed outward-oriented mesh, 0 outside, in between near holes).
  // `exact` sums van Oosterom-Strackee solid angles over every face, O(faces);
  // `winding_number` uses the Barill et al. far-field expansion (to second order) for
  // tree nodes farther than `beta` times their radius, exact sums below that. Measured
  // against the exact sum on a 5120-face sphere and the bunny at random points: beta 2
  // errs by up to 0.07 (mean 5e-3), beta 3 by up to 0.035 (mean 2e-3) at ~2.5x the
  // cost, beta 4 by up to 0.02. Clamped to beta >= 1. Thread-safe.
  double exact_winding_number(glm::dvec3 p) const;
  double winding_number(glm::dvec3 p, double beta = kDefaultBeta) const;
  static constexpr double kDefaultBeta = 3.0;
  // The largest error of winding_number at kDefaultBeta seen in those measurements,
  // with some margin: what callers deciding by thresholds must allow for.
  static constexpr double kWindingError = 0.04;

 private:
  struct Impl;
  explicit MeshQuery(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace dfm::mesh
