#include "render/image_textures.h"

#include "codegen/shader_generator.h"

namespace dfm::render {

void ImageTextures::drop(Array& array) {
  if (array.texture) gl_.DeleteTextures(1, &array.texture);
  array = Array{};
}

bool ImageTextures::stage(const sdf::Program& program, std::string* error) {
  return array_.stage([&](const Array& a) { return a.images == program.images; },
                      [&](Array* next) { return program.images.empty() || upload(program, next, error); });
}

void ImageTextures::bind(uint32_t program_id) {
  if (!array_.current().texture) return;
  gl_.ActiveTexture(GL_TEXTURE0 + kImageTextureUnit);
  gl_.BindTexture(GL_TEXTURE_2D_ARRAY, array_.current().texture);
  gl_.ActiveTexture(GL_TEXTURE0);
  const GLint location = gl_.GetUniformLocation(program_id, codegen::kImageArrayName);
  if (location >= 0) gl_.Uniform1i(location, kImageTextureUnit);
}

bool ImageTextures::upload(const sdf::Program& program, Array* out, std::string* error) {
  const int n = sdf::TextureImage::kLayerSize;
  const GLsizei layers = GLsizei(program.images.size());
  GLint max_layers = 0;
  gl_.GetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  if (layers > max_layers) {
    *error = "the scene's " + std::to_string(layers) + " images exceed this GL's " + std::to_string(max_layers) +
             " texture-array layers (GL_MAX_ARRAY_TEXTURE_LAYERS)";
    return false;
  }
  for (int i = 0; i < 64 && gl_.GetError() != GL_NO_ERROR; ++i) {
  }
  Array a;
  a.images = program.images;
  gl_.GenTextures(1, &a.texture);
  gl_.ActiveTexture(GL_TEXTURE0 + kImageTextureUnit);
  gl_.BindTexture(GL_TEXTURE_2D_ARRAY, a.texture);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_S, GL_REPEAT);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_WRAP_T, GL_REPEAT);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_BASE_LEVEL, 0);
  gl_.TexParameteri(GL_TEXTURE_2D_ARRAY, GL_TEXTURE_MAX_LEVEL, 0);
  gl_.PixelStorei(GL_UNPACK_ALIGNMENT, 4);
  gl_.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA8, n, n, layers, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  GLenum e = gl_.GetError();
  bool ok = e == GL_NO_ERROR;
  if (!ok)
    *error = std::string(e == GL_OUT_OF_MEMORY ? "out of GPU memory for" : "GL error while allocating") +
             " the texture array of the scene's " + std::to_string(layers) + " images (" +
             std::to_string(a.bytes() >> 20) + " MiB)";
  for (GLsizei i = 0; ok && i < layers; ++i)
    gl_.TexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, i, n, n, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                      program.images[size_t(i)]->rgba.data());
  if (ok && (e = gl_.GetError()) != GL_NO_ERROR) {
    ok = false;
    *error = std::string(e == GL_OUT_OF_MEMORY ? "out of GPU memory" : "GL error") +
             " while uploading the scene's images to the texture array";
  }
  gl_.BindTexture(GL_TEXTURE_2D_ARRAY, 0);
  gl_.ActiveTexture(GL_TEXTURE0);
  if (!ok) {
    drop(a);
    return false;
  }
  ++uploads_;
  *out = std::move(a);
  return true;
}

}  // namespace dfm::render
