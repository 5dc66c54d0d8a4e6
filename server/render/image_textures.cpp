#include "render/image_textures.h"

#include "codegen/shader_generator.h"

namespace dfm::render {
namespace {

constexpr TextureSlot kArraySlot{GL_TEXTURE_2D_ARRAY, kImageTextureUnit, GL_REPEAT,
                                 codegen::kImageArrayName};

}  // namespace

void ImageTextures::drop(Array& array) {
  delete_texture(gl_, &array.texture);
  array = Array{};
}

scene::Status ImageTextures::stage(const sdf::Program& program) {
  return array_.stage([&](const Array& a) { return a.images == program.images; },
                      [&](Array* next) {
                        return program.images.empty() ? scene::Status() : upload(program, next);
                      });
}

void ImageTextures::bind(uint32_t program_id) {
  bind_texture(gl_, kArraySlot, array_.current().texture, program_id);
}

scene::Status ImageTextures::upload(const sdf::Program& program, Array* out) {
  const int n = sdf::TextureImage::kLayerSize;
  const GLsizei layers = GLsizei(program.images.size());
  GLint max_layers = 0;
  gl_.GetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  if (layers > max_layers) {
    return scene::Status::precondition(
        "the scene's " + std::to_string(layers) + " images exceed this GL's " +
        std::to_string(max_layers) + " texture-array layers (GL_MAX_ARRAY_TEXTURE_LAYERS)");
  }
  Array& a = *out;
  a.images = program.images;
  a.texture = create_texture(gl_, kArraySlot);
  gl_.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA8, n, n, layers, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  GLenum e = gl_.GetError();
  scene::Status status;
  if (e != GL_NO_ERROR) {
    status = scene::Status::precondition(allocation_failure(e) + " the texture array of the scene's " +
                                         std::to_string(layers) + " images (" +
                                         std::to_string(a.bytes() >> 20) + " MiB)");
  }
  for (GLsizei i = 0; status.ok() && i < layers; ++i)
    gl_.TexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, i, n, n, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                      program.images[size_t(i)]->rgba.data());
  if (status.ok() && (e = gl_.GetError()) != GL_NO_ERROR) {
    status = scene::Status::precondition(upload_failure(e) +
                                         " while uploading the scene's images to the texture array");
  }
  unbind_texture(gl_, kArraySlot);
  if (status.ok()) ++uploads_;
  return status;  // a failure's texture is dropped by Staged::stage
}

}  // namespace dfm::render
