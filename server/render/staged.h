// A GPU resource staged beside the one in use (the grid atlas, grid_textures.h; the image
// array, image_textures.h): a new program's resource is made without touching the one the
// current program samples, and takes over only when the new program does (commit), or is
// dropped when it fails to link (discard). Also the texture setup both of them share: one
// linearly filtered texture of one level on a unit of its own, made with any stale GL
// error cleared so a failed allocation or upload is reported as such. Render thread only,
// with the renderer's context current.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "render/gl_api.h"
#include "scene/status.h"

namespace dfm::render {

template <typename T>
class Staged {
 public:
  explicit Staged(std::function<void(T&)> drop) : drop_(std::move(drop)) {}
  Staged(const Staged&) = delete;
  Staged& operator=(const Staged&) = delete;

  // Nothing to make when `serves(current())`; otherwise `make(&next)` builds the next one
  // into a default T. When it fails, what it had made so far is dropped, nothing is
  // staged and its Status is returned. A stage never committed is superseded.
  template <typename Serves, typename Make>
  scene::Status stage(Serves serves, Make make) {
    discard();
    if (serves(current_)) {
      pending_ = false;  // commit() keeps what is in use
      return {};
    }
    T next{};
    if (scene::Status made = make(&next); !made.ok()) {
      drop_(next);
      return made;
    }
    staged_ = std::move(next);
    pending_ = true;
    return {};
  }
  void commit() {
    if (!pending_) return;
    drop_(current_);
    current_ = std::move(staged_);
    staged_ = T{};
    pending_ = false;
  }
  void discard() {
    if (pending_) drop_(staged_);
    pending_ = false;
  }
  void release() {
    discard();
    drop_(current_);
  }
  const T& current() const { return current_; }

 private:
  std::function<void(T&)> drop_;
  T current_{};
  T staged_{};
  bool pending_ = false;
};

// Where and how a staged texture is sampled.
struct TextureSlot {
  GLenum target;        // GL_TEXTURE_3D (the grid atlas) or GL_TEXTURE_2D_ARRAY (images)
  int unit;             // the texture unit it is bound to while drawing
  GLint wrap;           // on every axis of the target (S, T, and R for 3D textures)
  const char* sampler;  // the shaders' uniform that samples it
};

// Creates a texture for `slot`, GL_LINEAR without mipmaps (hardware interpolation inside
// one level), and leaves it bound to the slot's unit, that unit active and the unpack
// alignment at 4, ready for TexImage3D. GL errors recorded before are cleared first: they
// were reported already (or never looked at) by the calls that made them, and would
// otherwise be taken for this texture's.
inline GLuint create_texture(GlApi& gl, const TextureSlot& slot) {
  for (int i = 0; i < 64 && gl.GetError() != GL_NO_ERROR; ++i) {
  }
  GLuint texture = 0;
  gl.GenTextures(1, &texture);
  gl.ActiveTexture(GL_TEXTURE0 + GLenum(slot.unit));
  gl.BindTexture(slot.target, texture);
  gl.TexParameteri(slot.target, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl.TexParameteri(slot.target, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(slot.target, GL_TEXTURE_WRAP_S, slot.wrap);
  gl.TexParameteri(slot.target, GL_TEXTURE_WRAP_T, slot.wrap);
  if (slot.target == GL_TEXTURE_3D) gl.TexParameteri(slot.target, GL_TEXTURE_WRAP_R, slot.wrap);
  gl.TexParameteri(slot.target, GL_TEXTURE_BASE_LEVEL, 0);
  gl.TexParameteri(slot.target, GL_TEXTURE_MAX_LEVEL, 0);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
  return texture;
}

// Undoes create_texture's binding: nothing bound to the slot's target, GL_TEXTURE0 active.
inline void unbind_texture(GlApi& gl, const TextureSlot& slot) {
  gl.BindTexture(slot.target, 0);
  gl.ActiveTexture(GL_TEXTURE0);
}

// Binds `texture` to the slot's unit and points `program_id`'s sampler at it (the program
// must be in use); leaves GL_TEXTURE0 active. Nothing when `texture` is 0.
inline void bind_texture(GlApi& gl, const TextureSlot& slot, GLuint texture, uint32_t program_id) {
  if (!texture) return;
  gl.ActiveTexture(GL_TEXTURE0 + GLenum(slot.unit));
  gl.BindTexture(slot.target, texture);
  gl.ActiveTexture(GL_TEXTURE0);
  const GLint location = gl.GetUniformLocation(program_id, slot.sampler);
  if (location >= 0) gl.Uniform1i(location, slot.unit);
}

// Deletes `*texture` when it names one, and zeroes it.
inline void delete_texture(GlApi& gl, GLuint* texture) {
  if (*texture) gl.DeleteTextures(1, texture);
  *texture = 0;
}

// How a texture's storage failed, to start a message: "out of GPU memory for" or "GL error
// while allocating" (followed by what was allocated).
inline std::string allocation_failure(GLenum e) {
  return e == GL_OUT_OF_MEMORY ? "out of GPU memory for" : "GL error while allocating";
}
// The same for its contents: "out of GPU memory" or "GL error" (followed by " while ...").
inline std::string upload_failure(GLenum e) {
  return e == GL_OUT_OF_MEMORY ? "out of GPU memory" : "GL error";
}

}  // namespace dfm::render
