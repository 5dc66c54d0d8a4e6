#include "render/grid_textures.h"

#include <algorithm>

#include "codegen/shader_generator.h"

namespace dfm::render {
namespace {

// Hardware trilinear inside one level; clamping keeps the atlas's outer faces from
// wrapping (the shader clamps each grid to its own region anyway).
constexpr TextureSlot kAtlasSlot{GL_TEXTURE_3D, kGridTextureUnit, GL_CLAMP_TO_EDGE,
                                 codegen::kGridAtlasName};

std::string extent(glm::ivec3 s) {
  return std::to_string(s.x) + " x " + std::to_string(s.y) + " x " + std::to_string(s.z);
}

}  // namespace

bool GridTextures::Atlas::holds(const sdf::Program& program) const {
  return grids == program.grids && offsets == program.grid_atlas.offsets && size == program.grid_atlas.size;
}

void GridTextures::drop(Atlas& atlas) {
  delete_texture(gl_, &atlas.texture);
  atlas = Atlas{};
}

scene::Status GridTextures::stage(const sdf::Program& program) {
  return atlas_.stage([&](const Atlas& a) { return a.holds(program); },
                      [&](Atlas* next) {
                        return program.grids.empty() ? scene::Status() : upload(program, next);
                      });
}

void GridTextures::bind(uint32_t program_id) {
  bind_texture(gl_, kAtlasSlot, atlas_.current().texture, program_id);
}

scene::Status GridTextures::upload(const sdf::Program& program, Atlas* out) {
  const sdf::GridAtlas& layout = program.grid_atlas;
  if (layout.offsets.size() != program.grids.size()) {
    return scene::Status::precondition(
        "dfm::render::GridTextures::upload(): the program's atlas layout does not match its grids");
  }
  GLint max_side = 0;
  gl_.GetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max_side);
  const std::string what = std::to_string(program.grids.size()) + " distance grid" +
                           (program.grids.size() == 1 ? "" : "s");
  if (layout.size.x > max_side || layout.size.y > max_side || layout.size.z > max_side) {
    return scene::Status::precondition(
        "the scene's " + what + " need a 3D texture atlas of " + extent(layout.size) +
        " texels; this GL allows at most " + std::to_string(max_side) +
        " per side (GL_MAX_3D_TEXTURE_SIZE): use fewer or smaller grids");
  }
  Atlas& a = *out;
  a.size = layout.size;
  a.grids = program.grids;
  a.offsets = layout.offsets;
  a.texture = create_texture(gl_, kAtlasSlot);
  // Texels between the grids' blocks stay undefined: the shader never reads them.
  gl_.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, a.size.x, a.size.y, a.size.z, 0, GL_RED, GL_FLOAT, nullptr);
  GLenum e = gl_.GetError();
  scene::Status status;
  if (e != GL_NO_ERROR) {
    status = scene::Status::precondition(
        allocation_failure(e) + " the 3D texture atlas of the scene's " + what + " (" +
        extent(a.size) + " texels, " + std::to_string(a.bytes() >> 20) + " MiB)");
  }
  // Each grid as its block: samples plus a border of copies of the outermost samples
  // (sdf::GridAtlas), one z slice at a time to bound the staging memory.
  const int pad = sdf::kGridAtlasPadding;
  std::vector<float> slice;
  for (size_t g = 0; status.ok() && g < program.grids.size(); ++g) {
    const sdf::DistanceGrid& grid = *program.grids[g];
    const glm::ivec3 n = grid.size, block = n + 2 * pad, corner = layout.offsets[g] - pad;
    slice.resize(size_t(block.x) * size_t(block.y));
    for (int bz = 0; bz < block.z; ++bz) {
      const int z = std::clamp(bz - pad, 0, n.z - 1);
      for (int by = 0; by < block.y; ++by) {
        const int y = std::clamp(by - pad, 0, n.y - 1);
        float* row = &slice[size_t(by) * size_t(block.x)];
        for (int bx = 0; bx < block.x; ++bx) row[bx] = grid.at(std::clamp(bx - pad, 0, n.x - 1), y, z);
      }
      gl_.TexSubImage3D(GL_TEXTURE_3D, 0, corner.x, corner.y, corner.z + bz, block.x, block.y, 1, GL_RED,
                        GL_FLOAT, slice.data());
    }
  }
  if (status.ok() && (e = gl_.GetError()) != GL_NO_ERROR) {
    status = scene::Status::precondition(upload_failure(e) + " while uploading the scene's " + what +
                                         " to the 3D texture atlas");
  }
  unbind_texture(gl_, kAtlasSlot);
  if (status.ok()) ++uploads_;
  return status;  // a failure's texture is dropped by Staged::stage
}

}  // namespace dfm::render
