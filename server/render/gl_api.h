// The OpenGL function table. Nothing links libGL/libOpenGL: every entry point is resolved
// through GlContext::get_proc_address, so one binary can hold EGL and OSMesa contexts whose
// gl* symbols would otherwise collide. Only <GL/glcorearb.h> is included (types, enums and
// PFNGL...PROC typedefs, no prototypes); <GL/gl.h> must never be mixed in with it.
#pragma once

#include <GL/glcorearb.h>

#include <string>

#include "scene/status.h"

namespace dfm::render {

class GlContext;

// Every entry the table holds, as X(PFNGL...PROC typedef, name without the "gl" prefix).
// All of them are OpenGL 3.3 core, so load() reporting one as missing means a broken driver,
// not an old one. Add new entries here; the struct and load() follow.
#define DFM_GL_FUNCTIONS(X)                                  \
  /* State and queries */                                    \
  X(PFNGLGETSTRINGPROC, GetString)                           \
  X(PFNGLGETSTRINGIPROC, GetStringi)                         \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                       \
  X(PFNGLGETINTEGER64VPROC, GetInteger64v)                   \
  X(PFNGLGETERRORPROC, GetError)                             \
  X(PFNGLVIEWPORTPROC, Viewport)                             \
  X(PFNGLSCISSORPROC, Scissor)                               \
  X(PFNGLCLEARPROC, Clear)                                   \
  X(PFNGLCLEARCOLORPROC, ClearColor)                         \
  X(PFNGLCLEARDEPTHPROC, ClearDepth)                         \
  X(PFNGLCLEARBUFFERFVPROC, ClearBufferfv)                   \
  X(PFNGLCLEARBUFFERUIVPROC, ClearBufferuiv)                 \
  X(PFNGLCLEARBUFFERIVPROC, ClearBufferiv)                   \
  X(PFNGLCLEARBUFFERFIPROC, ClearBufferfi)                   \
  X(PFNGLENABLEPROC, Enable)                                 \
  X(PFNGLDISABLEPROC, Disable)                               \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                           \
  X(PFNGLDEPTHMASKPROC, DepthMask)                           \
  X(PFNGLBLENDFUNCPROC, BlendFunc)                           \
  X(PFNGLBLENDFUNCSEPARATEPROC, BlendFuncSeparate)           \
  X(PFNGLBLENDEQUATIONPROC, BlendEquation)                   \
  X(PFNGLCOLORMASKIPROC, ColorMaski)                         \
  X(PFNGLCULLFACEPROC, CullFace)                             \
  X(PFNGLFRONTFACEPROC, FrontFace)                           \
  X(PFNGLLINEWIDTHPROC, LineWidth)                           \
  X(PFNGLPOLYGONOFFSETPROC, PolygonOffset)                   \
  /* Shaders and programs */                                 \
  X(PFNGLCREATESHADERPROC, CreateShader)                     \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                     \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                   \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                       \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)             \
  X(PFNGLDELETESHADERPROC, DeleteShader)                     \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                   \
  X(PFNGLATTACHSHADERPROC, AttachShader)                     \
  X(PFNGLDETACHSHADERPROC, DetachShader)                     \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                       \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                     \
  X(PFNGLGETACTIVEUNIFORMBLOCKIVPROC, GetActiveUniformBlockiv) \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)           \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                   \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                         \
  X(PFNGLBINDATTRIBLOCATIONPROC, BindAttribLocation)         \
  X(PFNGLBINDFRAGDATALOCATIONPROC, BindFragDataLocation)     \
  X(PFNGLGETATTRIBLOCATIONPROC, GetAttribLocation)           \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)         \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                           \
  X(PFNGLUNIFORM2IPROC, Uniform2i)                           \
  X(PFNGLUNIFORM1UIPROC, Uniform1ui)                         \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                           \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                           \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                           \
  X(PFNGLUNIFORM3IPROC, Uniform3i)                           \
  X(PFNGLUNIFORM4FPROC, Uniform4f)                           \
  X(PFNGLUNIFORM1FVPROC, Uniform1fv)                         \
  X(PFNGLUNIFORM2FVPROC, Uniform2fv)                         \
  X(PFNGLUNIFORM3FVPROC, Uniform3fv)                         \
  X(PFNGLUNIFORM4FVPROC, Uniform4fv)                         \
  X(PFNGLUNIFORMMATRIX3FVPROC, UniformMatrix3fv)             \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)             \
  X(PFNGLGETUNIFORMBLOCKINDEXPROC, GetUniformBlockIndex)     \
  X(PFNGLUNIFORMBLOCKBINDINGPROC, UniformBlockBinding)       \
  /* Buffers and vertex arrays */                            \
  X(PFNGLBINDBUFFERBASEPROC, BindBufferBase)                 \
  X(PFNGLBINDBUFFERRANGEPROC, BindBufferRange)               \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                         \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                         \
  X(PFNGLBUFFERDATAPROC, BufferData)                         \
  X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                   \
  X(PFNGLMAPBUFFERRANGEPROC, MapBufferRange)                 \
  X(PFNGLUNMAPBUFFERPROC, UnmapBuffer)                       \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                   \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)               \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)               \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)         \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)       \
  X(PFNGLVERTEXATTRIBIPOINTERPROC, VertexAttribIPointer)     \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)   \
  X(PFNGLDISABLEVERTEXATTRIBARRAYPROC, DisableVertexAttribArray) \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)                         \
  X(PFNGLDRAWARRAYSINSTANCEDPROC, DrawArraysInstanced)       \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                     \
  /* Textures */                                             \
  X(PFNGLGENTEXTURESPROC, GenTextures)                       \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                       \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D)                         \
  X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                   \
  X(PFNGLTEXIMAGE3DPROC, TexImage3D)                         \
  X(PFNGLTEXSUBIMAGE3DPROC, TexSubImage3D)                   \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)                   \
  X(PFNGLTEXBUFFERPROC, TexBuffer)                           \
  X(PFNGLGENERATEMIPMAPPROC, GenerateMipmap)                 \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                 \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                   \
  /* Framebuffers and readback */                            \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)               \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)               \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)     \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus) \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)         \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)             \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)             \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)       \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)   \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)       \
  X(PFNGLDRAWBUFFERSPROC, DrawBuffers)                       \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                         \
  X(PFNGLREADPIXELSPROC, ReadPixels)                         \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                       \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)               \
  /* Synchronisation and timing */                           \
  X(PFNGLFINISHPROC, Finish)                                 \
  X(PFNGLFLUSHPROC, Flush)                                   \
  X(PFNGLGENQUERIESPROC, GenQueries)                         \
  X(PFNGLDELETEQUERIESPROC, DeleteQueries)                   \
  X(PFNGLBEGINQUERYPROC, BeginQuery)                         \
  X(PFNGLENDQUERYPROC, EndQuery)                             \
  X(PFNGLQUERYCOUNTERPROC, QueryCounter)                     \
  X(PFNGLGETQUERYOBJECTUI64VPROC, GetQueryObjectui64v)       \
  X(PFNGLGETQUERYOBJECTIVPROC, GetQueryObjectiv)             \
  X(PFNGLFENCESYNCPROC, FenceSync)                           \
  X(PFNGLCLIENTWAITSYNCPROC, ClientWaitSync)                 \
  X(PFNGLGETSYNCIVPROC, GetSynciv)                           \
  X(PFNGLDELETESYNCPROC, DeleteSync)

// The table for one context: call through it (`gl.CreateShader(...)`) only while the
// context it was loaded from is current on the calling thread.
struct GlApi {
#define DFM_GL_DECLARE_MEMBER(type, name) type name = nullptr;
  DFM_GL_FUNCTIONS(DFM_GL_DECLARE_MEMBER)
#undef DFM_GL_DECLARE_MEMBER
  // OpenGL 4.2, resolved when present and never reported missing: use it only on a
  // context whose version says 4.2 or later (see load()'s note).
  PFNGLBINDIMAGETEXTUREPROC BindImageTexture = nullptr;

  // Resolves every entry through ctx.get_proc_address. Fails when any is unresolved, with
  // the unresolved "gl..." names, space separated, as the message. Entries that failed
  // stay null; the others are usable either way.
  // Note: glvnd (EGL) and Mesa's glapi (OSMesa) hand out a dispatch stub for any "gl*"
  // name, so an empty report does not prove the driver implements every entry; the context
  // being 3.3+ core is what guarantees that, and a null here means the loader itself failed.
  scene::Status load(GlContext& ctx);
};

// glGetString(name) as a std::string; "" when GetString is unloaded or returns null.
std::string gl_string(const GlApi& gl, GLenum name);

}  // namespace dfm::render
