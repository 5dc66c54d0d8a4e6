// Mesh files (mesh/mesh_io.h): every format round-trips bit for bit, polygons are
// triangulated, and damaged files are refused with a message that says what is wrong.
#include "mesh/mesh_io.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mesh_test_util.h"

namespace dfm::mesh {
namespace {

using test_util::cube_mesh;
using test_util::icosphere;

const MeshFormat kAllFormats[] = {MeshFormat::kOff,      MeshFormat::kObj,      MeshFormat::kPlyAscii,
                                  MeshFormat::kPlyBinary, MeshFormat::kStlAscii, MeshFormat::kStlBinary};

// The mesh as a set of triangles by position, each rotated to start at its smallest
// corner, so meshes that differ only in vertex order (STL has none) compare equal.
std::vector<std::array<float, 9>> canonical(const TriangleMesh& m) {
  std::vector<std::array<float, 9>> tris;
  for (const glm::uvec3& f : m.faces) {
    std::array<glm::vec3, 3> c{m.vertices[f.x], m.vertices[f.y], m.vertices[f.z]};
    auto less = [](const glm::vec3& a, const glm::vec3& b) {
      return std::tie(a.x, a.y, a.z) < std::tie(b.x, b.y, b.z);
    };
    const int first = int(std::min_element(c.begin(), c.end(), less) - c.begin());
    std::rotate(c.begin(), c.begin() + first, c.end());
    tris.push_back({c[0].x, c[0].y, c[0].z, c[1].x, c[1].y, c[1].z, c[2].x, c[2].y, c[2].z});
  }
  std::sort(tris.begin(), tris.end());
  return tris;
}

// Coordinates with all 24 bits of mantissa in use, so 6-digit text output would fail.
TriangleMesh awkward_mesh() {
  TriangleMesh m = icosphere(1, 1.0f / 3.0f);
  for (glm::vec3& v : m.vertices) v = v * 1.2345678f + glm::vec3(1e-3f, -7.7777777f, 123.456789f);
  return m;
}

TEST(MeshIo, FormatFromName) {
  EXPECT_EQ(format_from_name("model.off").value(), MeshFormat::kOff);
  EXPECT_EQ(format_from_name("dir.with.dots/Model.OBJ").value(), MeshFormat::kObj);
  EXPECT_EQ(format_from_name("x.ply").value(), MeshFormat::kPlyBinary);
  EXPECT_EQ(format_from_name("x.stl").value(), MeshFormat::kStlBinary);
  const auto unknown = format_from_name("scan.xyz");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find(".xyz"), std::string::npos) << unknown.status().message();
  EXPECT_FALSE(format_from_name("noextension").ok());
  EXPECT_FALSE(format_from_name("dir.d/noextension").ok());  // a dot in the folder is no extension
}

TEST(MeshIo, EveryFormatRoundTripsExactly) {
  const TriangleMesh original = awkward_mesh();
  for (MeshFormat f : kAllFormats) {
    SCOPED_TRACE(std::string(format_name(f)));
    const Result<std::string> bytes = write_mesh(original, f);
    ASSERT_TRUE(bytes.ok()) << bytes.status().message();
    const Result<TriangleMesh> back = read_mesh(bytes.value(), f);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_EQ(back.value().faces.size(), original.faces.size());
    EXPECT_EQ(canonical(back.value()), canonical(original));  // bit-exact positions
    if (f != MeshFormat::kStlAscii && f != MeshFormat::kStlBinary) {
      // Indexed formats keep the vertex order and the faces too.
      ASSERT_EQ(back.value().vertices.size(), original.vertices.size());
      EXPECT_TRUE(std::equal(original.vertices.begin(), original.vertices.end(), back.value().vertices.begin()));
      EXPECT_TRUE(std::equal(original.faces.begin(), original.faces.end(), back.value().faces.begin()));
    } else {
      // STL corners at the same position become one vertex again.
      EXPECT_EQ(back.value().vertices.size(), original.vertices.size());
    }
  }
}

TEST(MeshIo, EitherEncodingReadsUnderEitherName) {
  const TriangleMesh cube = cube_mesh();
  const std::string ascii = write_mesh(cube, MeshFormat::kPlyAscii).value();
  const std::string binary = write_mesh(cube, MeshFormat::kStlBinary).value();
  EXPECT_EQ(ascii.find("format ascii"), ascii.find("format"));
  EXPECT_TRUE(read_mesh(ascii, MeshFormat::kPlyBinary).ok());
  EXPECT_TRUE(read_mesh(binary, MeshFormat::kStlAscii).ok());
}

TEST(MeshIo, BinaryStlWhoseHeaderSaysSolidIsStillBinary) {
  // Many exporters write "solid <name>" into the 80-byte header of a binary file.
  std::string bytes = write_mesh(cube_mesh(), MeshFormat::kStlBinary).value();
  std::memcpy(&bytes[0], "solid cube", 10);
  const Result<TriangleMesh> m = read_mesh(bytes, MeshFormat::kStlBinary);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m.value().faces.size(), 12u);
  EXPECT_EQ(m.value().vertices.size(), 8u);
}

TEST(MeshIo, PolygonsAreTriangulatedWithoutFolding) {
  // An L-shaped hexagon (area 3) and a square (area 1): a fan from the reflex corner's
  // neighbour would fold, a correct triangulation keeps the area.
  const std::string off =
      "OFF\n10 2 0\n"
      "0 0 0\n2 0 0\n2 1 0\n1 1 0\n1 2 0\n0 2 0\n"
      "0 0 5\n1 0 5\n1 1 5\n0 1 5\n"
      "6 3 4 5 0 1 2\n"
      "4 6 7 8 9\n";
  const Result<TriangleMesh> m = read_mesh(off, MeshFormat::kOff);
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_EQ(m.value().faces.size(), 4u + 2u);
  double area = 0.0, signed_z = 0.0;
  for (const glm::uvec3& f : m.value().faces) {
    const glm::vec3 n = glm::cross(m.value().vertices[f.y] - m.value().vertices[f.x],
                                   m.value().vertices[f.z] - m.value().vertices[f.x]);
    area += 0.5 * glm::length(n);
    signed_z += 0.5 * n.z;
  }
  EXPECT_NEAR(area, 4.0, 1e-6);
  EXPECT_NEAR(signed_z, 4.0, 1e-6);  // all counter-clockwise, as the polygons were
}

TEST(MeshIo, ObjIndexFormsAndNegativeIndices) {
  const std::string obj =
      "# a comment\n"
      "o thing\n"
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
      "vt 0 0\nvn 0 0 1\n"
      "f 1/1/1 2/1/1 3/1/1\n"
      "f 1//1 3//1 4//1\n"
      "f -4 -1 -3\n"
      "usemtl x\r\n"
      "l 1 2\n";
  const Result<TriangleMesh> m = read_mesh(obj, MeshFormat::kObj);
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_EQ(m.value().faces.size(), 3u);
  EXPECT_EQ(m.value().faces[0], glm::uvec3(0, 1, 2));
  EXPECT_EQ(m.value().faces[1], glm::uvec3(0, 2, 3));
  EXPECT_EQ(m.value().faces[2], glm::uvec3(0, 3, 1));
}

void expect_error(const Result<TriangleMesh>& r, const std::string& needle) {
  ASSERT_FALSE(r.ok()) << "accepted, expected an error containing '" << needle << "'";
  EXPECT_EQ(r.status().code(), scene::ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.status().message().rfind("mesh: ", 0), 0u) << r.status().message();
  EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
}

TEST(MeshIo, EmptyFilesAreRefused) {
  for (MeshFormat f : kAllFormats) expect_error(read_mesh("", f), "empty");
}

TEST(MeshIo, TruncatedBinaryStlSaysSo) {
  std::string bytes = write_mesh(cube_mesh(), MeshFormat::kStlBinary).value();
  ASSERT_EQ(bytes.size(), 84u + 12u * 50u);
  expect_error(read_mesh(bytes.substr(0, bytes.size() - 10), MeshFormat::kStlBinary), "truncated");
  expect_error(read_mesh(bytes.substr(0, 40), MeshFormat::kStlBinary), "too short");
  // A header announcing more triangles than there are.
  bytes[80] = char(200);
  expect_error(read_mesh(bytes, MeshFormat::kStlBinary), "announces 200 triangles");
}

TEST(MeshIo, AsciiStlErrorsNameTheLine) {
  expect_error(read_mesh("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\n",
                         MeshFormat::kStlAscii),
               "line 5");
  expect_error(read_mesh("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n",
                         MeshFormat::kStlAscii),
               "truncated");
  expect_error(read_mesh("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                         "vertex 0 1 nan\nendloop\nendfacet\nendsolid x\n",
                         MeshFormat::kStlAscii),
               "non-finite");
}

TEST(MeshIo, PlyHeaderThatLiesIsRefused) {
  const std::string good = write_mesh(cube_mesh(), MeshFormat::kPlyAscii).value();
  ASSERT_TRUE(read_mesh(good, MeshFormat::kPlyAscii).ok());
  // Says 800 vertices, has 8: more than the data could hold.
  std::string lie = good;
  lie.replace(lie.find("element vertex 8"), 16, "element vertex 800");
  expect_error(read_mesh(lie, MeshFormat::kPlyAscii), "header says 800 vertices");
  // Says 9 vertices, has 8 (then face lines are read as the ninth vertex): plausible
  // sizes, but the data does not parse as the header describes.
  lie = good;
  lie.replace(lie.find("element vertex 8"), 16, "element vertex 9");
  expect_error(read_mesh(lie, MeshFormat::kPlyAscii), "PLY");
  // Binary, cut short.
  const std::string binary = write_mesh(cube_mesh(), MeshFormat::kPlyBinary).value();
  expect_error(read_mesh(binary.substr(0, binary.size() - 20), MeshFormat::kPlyBinary), "PLY");
  expect_error(read_mesh("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", MeshFormat::kPlyAscii),
               "end_header");
}

TEST(MeshIo, BadIndicesNameFaceAndVertex) {
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n", MeshFormat::kObj),
               "face 2 (OBJ line 5) refers to vertex 9 of 3");
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", MeshFormat::kObj), "refers to vertex -4 of 3");
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", MeshFormat::kObj), "count from 1");
  const Result<TriangleMesh> off = read_mesh("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", MeshFormat::kOff);
  ASSERT_FALSE(off.ok());
  EXPECT_NE(off.status().message().find("OFF"), std::string::npos) << off.status().message();
}

TEST(MeshIo, ObjWithoutFacesOrWithBadNumbers) {
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\n", MeshFormat::kObj), "OBJ file has no faces");
  expect_error(read_mesh("v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n", MeshFormat::kObj), "OBJ line 2");
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", MeshFormat::kObj), "vertex 2 has a non-finite");
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n", MeshFormat::kObj), "non-finite");
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nv 0 1e39 0\nf 1 2 3\n", MeshFormat::kObj), "non-finite");
  // Only degenerate faces.
  expect_error(read_mesh("v 0 0 0\nv 1 0 0\nf 1 1 2\n", MeshFormat::kObj), "degenerate");
}

TEST(MeshIo, OffHeaderChecks) {
  expect_error(read_mesh("PLY\n3 1 0\n", MeshFormat::kOff), "not an OFF file");
  expect_error(read_mesh("OFF\n3 -1 0\n", MeshFormat::kOff), "non-negative");
  expect_error(read_mesh("OFF\n3000000 1 0\n0 0 0\n", MeshFormat::kOff), "header says 3000000 vertices");
  const std::string good = write_mesh(cube_mesh(), MeshFormat::kOff).value();
  expect_error(read_mesh(good.substr(0, good.size() / 2), MeshFormat::kOff), "OFF");
}

TEST(MeshIo, WrongFormatAndGarbageAreErrorsNotCrashes) {
  const std::string off = write_mesh(cube_mesh(), MeshFormat::kOff).value();
  expect_error(read_mesh(off, MeshFormat::kPlyAscii), "not a PLY file");
  expect_error(read_mesh(off, MeshFormat::kStlBinary), "STL");
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    std::string junk(size_t(1 + rng() % 3000), '\0');
    for (char& c : junk) c = char(rng() & 0xff);
    if (trial % 5 == 0) junk = "ply\n" + junk;    // get past the first check
    if (trial % 5 == 1) junk = "OFF\n" + junk;
    if (trial % 5 == 2) junk = "solid " + junk;
    for (MeshFormat f : kAllFormats) {
      const Result<TriangleMesh> r = read_mesh(junk, f);
      if (r.ok()) {
        EXPECT_TRUE(check_mesh(r.value()).ok());  // anything accepted must be valid
      } else {
        EXPECT_EQ(r.status().message().rfind("mesh: ", 0), 0u) << r.status().message();
      }
    }
  }
}

TEST(MeshIo, WriteRefusesInvalidMeshes) {
  TriangleMesh m = cube_mesh();
  m.faces.emplace_back(0, 1, 8);
  const Result<std::string> r = write_mesh(m, MeshFormat::kOff);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("face 12 refers to vertex 8 of 8"), std::string::npos) << r.status().message();
  m = cube_mesh();
  m.vertices[3].y = std::nanf("");
  EXPECT_FALSE(write_mesh(m, MeshFormat::kStlBinary).ok());
  EXPECT_FALSE(write_mesh(TriangleMesh{}, MeshFormat::kObj).ok());
}

TEST(MeshIo, FilesOnDisk) {
  const std::string path = std::string(DFM_TEST_OUTPUT_DIR) + "/mesh_io_cube.ply";
  ASSERT_TRUE(write_mesh_file(cube_mesh(), path, MeshFormat::kPlyBinary).ok());
  const Result<TriangleMesh> back = read_mesh_file(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back.value().faces.size(), 12u);
  const Result<TriangleMesh> missing = read_mesh_file(std::string(DFM_TEST_OUTPUT_DIR) + "/no_such_file.obj");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("cannot open"), std::string::npos);
}

TEST(MeshIo, ReadsTheTestMeshes) {
  const std::string bunny = test_util::data_mesh("stanford-bunny.obj");
  if (!test_util::have_file(bunny)) GTEST_SKIP() << "no " << bunny;
  const Result<TriangleMesh> m = read_mesh_file(bunny);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m.value().vertices.size(), 35947u);  // data/README.md
  EXPECT_EQ(m.value().faces.size(), 69451u);
}

}  // namespace
}  // namespace dfm::mesh
