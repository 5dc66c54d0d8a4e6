// The GPU side of a program's images (§5.9.1, §5.9.2): all of them as the layers of ONE
// RGBA8 2D array texture (sdf::TextureImage::kLayerSize square), sampled GL_LINEAR with
// GL_REPEAT, without mipmaps (shaders/sdf/materials.glsl). One texture unit holds any
// number of images, up to GL_MAX_ARRAY_TEXTURE_LAYERS (at least 256; scenes hold at most
// scene::kMaxImages), so the 8-unit limit of §5.9.1 never binds; a scene that does not fit
// is refused with a message like a compile error, never a crash.
//
// As with the grid atlas (grid_textures.h): staged beside the array in use (staged.h),
// committed once the new program serves, and uploaded only when the set of images
// (shared_ptr identity, in order) changes. Renderer only, on its GL thread, with its context current.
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

// The texture unit the array is bound to while drawing (0: the probe's points, 1: grids).
constexpr int kImageTextureUnit = 2;

class ImageTextures {
 public:
  explicit ImageTextures(GlApi& gl) : gl_(gl) {}
  ImageTextures(const ImageTextures&) = delete;
  ImageTextures& operator=(const ImageTextures&) = delete;

  // As GridTextures::stage: fails, with the reason, when the images exceed
  // GL_MAX_ARRAY_TEXTURE_LAYERS or the GPU's memory.
  scene::Status stage(const sdf::Program& program);
  void commit() { array_.commit(); }
  void discard() { array_.discard(); }
  // Binds the array in use to kImageTextureUnit and points the program's sampler at it;
  // leaves GL_TEXTURE0 active. Nothing for programs without images.
  void bind(uint32_t program_id);
  size_t memory_bytes() const { return array_.current().bytes(); }
  uint64_t upload_count() const { return uploads_; }
  void release() { array_.release(); }

 private:
  struct Array {
    uint32_t texture = 0;
    std::vector<std::shared_ptr<const sdf::TextureImage>> images;
    size_t bytes() const {
      return images.size() * sdf::TextureImage::kLayerSize * sdf::TextureImage::kLayerSize * 4;
    }
  };
  // Makes *out (a default Array); on failure *out may hold a texture for drop() to delete.
  scene::Status upload(const sdf::Program& program, Array* out);
  void drop(Array& array);

  GlApi& gl_;
  Staged<Array> array_{[this](Array& a) { drop(a); }};
  uint64_t uploads_ = 0;
};

}  // namespace dfm::render
