#include "render/gl_api.h"

#include "render/gl_context.h"

namespace dfm::render {

scene::Status GlApi::load(GlContext& ctx) {
  std::string missing;
  // get_proc_address returns void*; converting that to a function pointer is conditionally
  // supported in C++ and always fine on the POSIX platforms this builds for (dlsym relies on it).
#define DFM_GL_LOAD_MEMBER(type, name)                                      \
  name = reinterpret_cast<type>(ctx.get_proc_address("gl" #name));         \
  if (name == nullptr) {                                                    \
    if (!missing.empty()) missing.push_back(' ');                           \
    missing.append("gl" #name);                                             \
  }
  DFM_GL_FUNCTIONS(DFM_GL_LOAD_MEMBER)
#undef DFM_GL_LOAD_MEMBER
  BindImageTexture = reinterpret_cast<PFNGLBINDIMAGETEXTUREPROC>(ctx.get_proc_address("glBindImageTexture"));
  if (!missing.empty()) return scene::Status::precondition(missing);
  return {};
}

std::string gl_string(const GlApi& gl, GLenum name) {
  if (gl.GetString == nullptr) return {};
  const GLubyte* text = gl.GetString(name);
  return text == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(text));
}

}  // namespace dfm::render
