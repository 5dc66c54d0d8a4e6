#include "mesh/df_file.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "mesh/clipped_field.h"

namespace dfm::mesh {
namespace {

using scene::Result;
using scene::Status;

// Bytes are assembled explicitly so the files are little-endian on any host.
void put_u32(std::string& out, uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(char((v >> (8 * k)) & 0xffu));
}

uint32_t get_u32(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

// Enough for 1 GiB of samples; beyond that nobody should be handed a .df.
constexpr size_t kMaxDfSamples = size_t(1) << 28;

}  // namespace

Result<sdf::DistanceGrid> read_df(std::string_view bytes) {
  if (bytes.size() < kDfHeaderBytes) {
    return Status::invalid("df: file is " + std::to_string(bytes.size()) +
                           " bytes, shorter than the 16-byte header");
  }
  int32_t h[4];
  for (int k = 0; k < 4; ++k) h[k] = int32_t(get_u32(bytes.data() + 4 * k));
  static const char* kNames[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (h[a] < 2 || h[a] > kMaxDfSamplesPerAxis) {
      return Status::invalid(std::string("df: samples along ") + kNames[a] + " must be in [2, " +
                             std::to_string(kMaxDfSamplesPerAxis) + "], the header says " +
                             std::to_string(h[a]));
    }
  }
  if (h[3] < 1) {
    return Status::invalid("df: samples per unit must be >= 1, the header says " + std::to_string(h[3]));
  }
  const size_t count = size_t(h[0]) * size_t(h[1]) * size_t(h[2]);
  const size_t expected = kDfHeaderBytes + 4 * count;
  if (bytes.size() != expected) {
    return Status::invalid("df: a " + std::to_string(h[0]) + "x" + std::to_string(h[1]) + "x" +
                           std::to_string(h[2]) + " grid takes " + std::to_string(expected) +
                           " bytes, the file has " + std::to_string(bytes.size()) +
                           (bytes.size() < expected ? " (truncated)" : " (trailing data)"));
  }
  sdf::DistanceGrid grid;
  grid.size = glm::ivec3(h[0], h[1], h[2]);
  grid.spacing = 1.0f / float(h[3]);
  // The format has no origin: centre the grid on the world origin.
  grid.origin = -0.5f * glm::vec3(grid.size - 1) * grid.spacing;
  grid.values.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const uint32_t u = get_u32(bytes.data() + kDfHeaderBytes + 4 * i);
    float v;
    std::memcpy(&v, &u, sizeof v);
    if (!std::isfinite(v)) {
      const size_t x = i % size_t(h[0]), y = (i / size_t(h[0])) % size_t(h[1]), z = i / (size_t(h[0]) * h[1]);
      return Status::invalid("df: sample (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
                             std::to_string(z) + ") is not a finite number");
    }
    grid.values[i] = v;
  }
  return grid;
}

Result<std::string> write_df(const sdf::DistanceGrid& grid) {
  if (!grid.valid()) return Status::invalid("df: the grid is invalid (size below 2 or values missing)");
  for (int a = 0; a < 3; ++a) {
    if (grid.size[a] > kMaxDfSamplesPerAxis) {
      return Status::invalid("df: at most " + std::to_string(kMaxDfSamplesPerAxis) +
                             " samples per axis, the grid has " + std::to_string(grid.size[a]));
    }
  }
  const double per_unit = 1.0 / double(grid.spacing);
  const long n = std::lround(per_unit);
  if (n < 1 || n > INT32_MAX) {
    return Status::invalid("df: spacing " + std::to_string(grid.spacing) +
                           " is not 1/n for a whole number n >= 1 of samples per unit");
  }
  if (std::fabs(double(n) - per_unit) > 1e-3 * per_unit) {
    return Status::invalid("df: spacing " + std::to_string(grid.spacing) + " is " + std::to_string(per_unit) +
                           " samples per unit; .df stores a whole number (sample with a spacing of 1/n)");
  }
  std::string out;
  out.reserve(kDfHeaderBytes + grid.byte_size());
  put_u32(out, uint32_t(grid.size.x));
  put_u32(out, uint32_t(grid.size.y));
  put_u32(out, uint32_t(grid.size.z));
  put_u32(out, uint32_t(n));
  for (size_t i = 0; i < grid.values.size(); ++i) {
    const float v = grid.values[i];
    if (!std::isfinite(v)) {
      return Status::invalid("df: sample " + std::to_string(i) + " is not a finite number");
    }
    uint32_t u;
    std::memcpy(&u, &v, sizeof u);
    put_u32(out, u);
  }
  return out;
}

Result<sdf::DistanceGrid> sample_program_grid(const sdf::Program& program, glm::vec3 box_min,
                                              glm::vec3 box_max, int samples_per_unit,
                                              const ProgressFn& progress,
                                              const std::atomic<bool>* cancel) {
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(box_min[a]) || !std::isfinite(box_max[a]) || !(box_min[a] < box_max[a])) {
      return Status::invalid("df: the box must be finite with box_min below box_max on every axis");
    }
  }
  if (samples_per_unit < 1) {
    return Status::invalid("df: samples_per_unit must be >= 1, got " + std::to_string(samples_per_unit));
  }
  if (!program_is_valid(program)) return Status::invalid("df: the program is malformed");
  sdf::DistanceGrid grid;
  grid.spacing = 1.0f / float(samples_per_unit);
  grid.origin = box_min;
  size_t total = 1;
  for (int a = 0; a < 3; ++a) {
    const double samples = std::floor(double(box_max[a] - box_min[a]) * samples_per_unit) + 1.0;
    if (samples > kMaxDfSamplesPerAxis) {
      return Status::invalid("df: the box needs " + std::to_string(long(samples)) +
                             " samples along one axis, at most " + std::to_string(kMaxDfSamplesPerAxis) +
                             " fit in a .df file (use fewer samples per unit)");
    }
    grid.size[a] = std::max(2, int(samples));
    total *= size_t(grid.size[a]);
  }
  if (total > kMaxDfSamples) {
    return Status::invalid("df: " + std::to_string(total) + " samples is more than the " +
                           std::to_string(kMaxDfSamples) + " allowed (use fewer samples per unit)");
  }
  grid.values.resize(total);
  const size_t slice = size_t(grid.size.x) * grid.size.y;
  std::vector<glm::vec3> pts;
  const int slab = std::max(1, int(262144 / slice));
  for (int z0 = 0; z0 < grid.size.z; z0 += slab) {
    if (cancelled(cancel)) return Status::precondition("export cancelled");
    const int z1 = std::min(grid.size.z, z0 + slab);
    pts.clear();
    for (int z = z0; z < z1; ++z)
      for (int y = 0; y < grid.size.y; ++y)
        for (int x = 0; x < grid.size.x; ++x) pts.push_back(grid.origin + glm::vec3(x, y, z) * grid.spacing);
    sdf::evaluate_distances(program, pts.data(), pts.size(), grid.values.data() + size_t(z0) * slice,
                            nullptr, 0);
    if (progress) progress(float(z1) / float(grid.size.z), "sampling");
  }
  return grid;
}

}  // namespace dfm::mesh
