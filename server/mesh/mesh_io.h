// Triangle meshes in and out of the modeler (§5.11): OFF (the thesis's format), PLY
// (ASCII and binary), OBJ and STL (ASCII and binary). Reading validates everything a file
// can get wrong — truncation, header counts that lie, indices out of range, NaN or
// infinite coordinates — and says what was wrong; polygons with more than three corners
// are triangulated. Pure C++ interface; CGAL stays in mesh_io.cpp.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "scene/status.h"
#include "sdf/glsl.h"

namespace dfm::mesh {

using scene::Result;
using scene::Status;

// An indexed triangle soup. Faces are counter-clockwise seen from outside (the outward
// normal is (v1 - v0) x (v2 - v0)) for meshes this layer produces.
struct TriangleMesh {
  std::vector<glm::vec3> vertices;
  std::vector<glm::uvec3> faces;
};

// Reading accepts either encoding of PLY and STL whichever variant is named (the file's
// header says which it is); writing produces exactly the named one.
enum class MeshFormat {
  kOff,
  kObj,
  kPlyAscii,
  kPlyBinary,  // binary_little_endian
  kStlAscii,
  kStlBinary,
};

// "off", "obj", "ply (ascii)", ... for messages.
std::string_view format_name(MeshFormat format);

// The format of a file name by its extension, case-insensitive: .off, .obj, .ply
// (kPlyBinary), .stl (kStlBinary). Anything else is an error naming the extension.
Result<MeshFormat> format_from_name(std::string_view file_name);

// Parses a whole file's bytes. Errors start with "mesh: " and name the problem, e.g.
// "mesh: OBJ file has no faces", "mesh: face 12 refers to vertex 900 of 800".
// Degenerate faces (two equal corner indices) are dropped; a file whose faces are all
// dropped is an error.
Result<TriangleMesh> read_mesh(std::string_view bytes, MeshFormat format);

// Reads a file from disk, the format taken from its extension.
Result<TriangleMesh> read_mesh_file(const std::string& path);

// Serializes `mesh` (full float precision in the text formats, locale-independent).
// Fails on an invalid mesh (see check_mesh).
Result<std::string> write_mesh(const TriangleMesh& mesh, MeshFormat format);

// Writes `mesh` to `path` in `format`.
Status write_mesh_file(const TriangleMesh& mesh, const std::string& path, MeshFormat format);

// ok() when the mesh has at least one face, every coordinate is finite and every index
// names a vertex; otherwise an error naming the first offence.
Status check_mesh(const TriangleMesh& mesh);

}  // namespace dfm::mesh
