// The .df distance-grid file of the thesis (§5.11.1): "a header of four integers,
// specifying the x, y, and z range of the volume, and the amount of intersections per
// unit; then, the raw data is dumped". Other programs read and write these files, so the
// exact layout is a contract:
//
//   offset  size            type                  meaning
//   0       4               int32, little-endian  nx: samples along x, 2..1024
//   4       4               int32, little-endian  ny: samples along y, 2..1024
//   8       4               int32, little-endian  nz: samples along z, 2..1024
//   12      4               int32, little-endian  n: samples per world unit, >= 1;
//                                                 the spacing between samples is 1/n
//   16      4*nx*ny*nz      float32 (IEEE 754),   signed distances in world units,
//                           little-endian         negative inside; sample (x, y, z) is at
//                                                 byte 16 + 4 * (x + nx * (y + ny * z)),
//                                                 i.e. x varies fastest, then y, then z
//
// The file ends right after the last sample (its size is exactly 16 + 4*nx*ny*nz bytes)
// and every sample is finite. There is no origin in the format: a grid read from a .df
// file is placed with its centre at the world origin, origin = -(size - 1) / (2 n).
// Because the header stores samples per unit as an integer, only grids whose spacing is
// 1/n for an integer n can be written without moving samples; write_df stores
// round(1 / spacing) and refuses spacings for which that would be 0 (spacing > 2) or
// would change the spacing by more than 0.1% (a grid meant for .df should be sampled
// with sample_program_grid, which uses such spacings).
#pragma once

#include <atomic>
#include <string>
#include <string_view>

#include "mesh/progress.h"
#include "scene/status.h"
#include "sdf/distance_grid.h"
#include "sdf/program.h"

namespace dfm::mesh {

constexpr int kMaxDfSamplesPerAxis = 1024;
constexpr size_t kDfHeaderBytes = 16;

// Parses a .df file; errors start with "df: " and name the offending field.
scene::Result<sdf::DistanceGrid> read_df(std::string_view bytes);

// Serializes a grid (see the layout above). Errors: an invalid grid (size < 2 or > 1024
// on an axis, wrong number of values, non-finite values) or a spacing .df cannot store.
scene::Result<std::string> write_df(const sdf::DistanceGrid& grid);

// Samples the field of `program` in the box [box_min, box_max] at `samples_per_unit`
// samples per world unit (spacing 1 / samples_per_unit), origin = box_min and
// floor((box_max - box_min) * samples_per_unit) + 1 samples per axis, so the grid can be
// written as .df unchanged. Errors: an empty or non-finite box, samples_per_unit < 1, more
// than 1024 samples on an axis, a malformed program. `progress` (stage "sampling") and
// `cancel` may be null; cancellation returns kFailedPrecondition "export cancelled".
scene::Result<sdf::DistanceGrid> sample_program_grid(const sdf::Program& program,
                                                     glm::vec3 box_min, glm::vec3 box_max,
                                                     int samples_per_unit,
                                                     const ProgressFn& progress = nullptr,
                                                     const std::atomic<bool>* cancel = nullptr);

}  // namespace dfm::mesh
