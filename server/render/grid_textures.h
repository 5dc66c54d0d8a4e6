// The GPU side of a program's distance grids (§3.9, §5.11.1): all of them in ONE R32F 3D
// texture, the atlas, at the places sdf::Program::grid_atlas gives (scene/flatten.h packs
// them, with a texel of padding around each), filtered GL_LINEAR so the hardware
// interpolates trilinearly (shaders/sdf/grid.glsl). One texture rather than a fixed number
// of units (the thesis's four import slots): any number of grids fits, up to
// GL_MAX_3D_TEXTURE_SIZE per side and the GPU's memory, and a scene that does not fit is
// refused with a message like a compile error, never a crash.
//
// Uploads happen only when the set of grids changes: a program whose grids are the same
// objects (shared_ptr identity) in the same layout as the atlas in use keeps it, so a
// topology edit elsewhere in the scene, or any parameter edit, uploads nothing.
//
// Used by the renderer only, on its GL thread, with its context current.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "render/gl_api.h"
#include "render/staged.h"
#include "scene/status.h"
#include "sdf/program.h"

namespace dfm::render {

// The texture unit the atlas is bound to while drawing; unit 0 is the probe's points.
constexpr int kGridTextureUnit = 1;

class GridTextures {
 public:
  explicit GridTextures(GlApi& gl) : gl_(gl) {}
  GridTextures(const GridTextures&) = delete;
  GridTextures& operator=(const GridTextures&) = delete;

  // Readies the atlas for `program` without touching the one in use, so a program that
  // then fails to compile leaves the previous program with its own atlas: stage, then
  // commit() once the new program is in use, or discard(). Nothing is uploaded when the
  // program's grids are the atlas's (or the staged one's). Fails, with the reason, when the
  // atlas exceeds GL_MAX_3D_TEXTURE_SIZE or the GPU's memory.
  scene::Status stage(const sdf::Program& program);
  void commit() { atlas_.commit(); }
  void discard() { atlas_.discard(); }

  // Binds the atlas in use to kGridTextureUnit and points `program_id`'s sampler at it
  // (the program must be in use); leaves GL_TEXTURE0 active. Nothing for programs
  // without grids.
  void bind(uint32_t program_id);

  // Bytes of GPU memory the atlas in use takes (texels * 4), 0 without grids.
  size_t memory_bytes() const { return atlas_.current().bytes(); }
  // Grows by one with every atlas uploaded: for tests and statistics.
  uint64_t upload_count() const { return uploads_; }

  // Deletes the textures; the context must be current.
  void release() { atlas_.release(); }

 private:
  struct Atlas {
    uint32_t texture = 0;
    glm::ivec3 size{0};
    std::vector<std::shared_ptr<const sdf::DistanceGrid>> grids;
    std::vector<glm::ivec3> offsets;
    size_t bytes() const { return size_t(size.x) * size_t(size.y) * size_t(size.z) * sizeof(float); }
    bool holds(const sdf::Program& program) const;
  };
  // Makes *out (a default Atlas) for `program`'s grids; on failure *out may hold a texture
  // for drop() to delete.
  scene::Status upload(const sdf::Program& program, Atlas* out);
  void drop(Atlas& atlas);

  GlApi& gl_;
  Staged<Atlas> atlas_{[this](Atlas& a) { drop(a); }};
  uint64_t uploads_ = 0;
};

}  // namespace dfm::render
