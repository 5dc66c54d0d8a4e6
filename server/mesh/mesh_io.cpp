// Mesh files. OFF and PLY are parsed by CGAL's readers (PLY's many encodings and property
// types are where a library earns its keep) behind a header check of our own, so that a
// header that lies about its counts gets a message saying so instead of a bare failure.
// OBJ and STL are parsed here: CGAL 5.5's OBJ reader rejects an out-of-range index
// without saying which (and lets index n+1 through its own bound check), and its STL
// reader guesses ASCII from a leading "solid", which many binary exporters write into
// their 80-byte header, and cannot tell a truncated binary file from a short one. All
// writers are CGAL's.
#include "mesh/mesh_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <locale>
#include <sstream>
#include <unordered_map>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/IO/OFF.h>
#include <CGAL/IO/OBJ.h>
#include <CGAL/IO/PLY.h>
#include <CGAL/IO/STL.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>

namespace dfm::mesh {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Polygon = std::vector<std::size_t>;

// What the parsers produce before validation and triangulation.
struct Soup {
  std::vector<std::array<double, 3>> points;
  std::vector<Polygon> polygons;
};

Status invalid(const std::string& m) { return Status::invalid("mesh: " + m); }

std::string upper_name(MeshFormat f) {
  switch (f) {
    case MeshFormat::kOff: return "OFF";
    case MeshFormat::kObj: return "OBJ";
    case MeshFormat::kPlyAscii: case MeshFormat::kPlyBinary: return "PLY";
    case MeshFormat::kStlAscii: case MeshFormat::kStlBinary: return "STL";
  }
  return "mesh";
}

// -- small text helpers (locale-independent: std::from_chars never looks at a locale) --

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

// Splits one line into whitespace-separated tokens.
void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
}

// A file's own text quoted in a message: at most `max` bytes, anything unprintable as '?'.
std::string quoted(std::string_view s, size_t max = 32) {
  std::string r(s.substr(0, max));
  for (char& c : r) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 32 || u > 126) c = '?';
  }
  return "'" + r + (s.size() > max ? "...'" : "'");
}

bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // from_chars rejects '+'
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_int(std::string_view s, long long& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

// Iterates over lines (without their terminator), counting from 1.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++number_;
    return true;
  }
  size_t number() const { return number_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  size_t number_ = 0;
};

// -- OBJ --

Result<Soup> parse_obj(std::string_view bytes) {
  Soup soup;
  // Positive indices may refer forward (to vertices defined later), so they are checked
  // once every vertex is known; remember where each face came from for the message.
  std::vector<size_t> face_lines;
  std::vector<std::vector<long long>> written;
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  while (lines.next(line)) {
    split(line, tok);
    if (tok.empty() || tok[0].front() == '#') continue;
    const std::string_view key = tok[0];
    if (key == "v") {
      std::array<double, 3> p{};
      if (tok.size() < 4 || tok.size() > 7 || !parse_double(tok[1], p[0]) ||
          !parse_double(tok[2], p[1]) || !parse_double(tok[3], p[2])) {
        return invalid("OBJ line " + std::to_string(lines.number()) +
                       ": a vertex needs three numbers ('v x y z')");
      }
      soup.points.push_back(p);
    } else if (key == "f") {
      if (tok.size() < 4) {
        return invalid("OBJ line " + std::to_string(lines.number()) +
                       ": a face needs at least three vertices");
      }
      Polygon poly;
      std::vector<long long> as_written;
      for (size_t k = 1; k < tok.size(); ++k) {
        // "v", "v/vt", "v//vn" or "v/vt/vn": only the vertex index matters here.
        const std::string_view t = tok[k].substr(0, tok[k].find('/'));
        long long i = 0;
        if (!parse_int(t, i) || i == 0) {
          return invalid("OBJ line " + std::to_string(lines.number()) + ": " + quoted(tok[k]) +
                       " is not a vertex index (they count from 1)");
        }
        as_written.push_back(i);
        // Negative indices count back from the latest vertex (-1 = the last one so far).
        const long long resolved = i > 0 ? i - 1 : static_cast<long long>(soup.points.size()) + i;
        if (resolved < 0) {
          return invalid("face " + std::to_string(soup.polygons.size() + 1) + " (OBJ line " +
                         std::to_string(lines.number()) + ") refers to vertex " +
                         std::to_string(i) + " of " + std::to_string(soup.points.size()));
        }
        poly.push_back(static_cast<size_t>(resolved));
      }
      soup.polygons.push_back(std::move(poly));
      written.push_back(std::move(as_written));
      face_lines.push_back(lines.number());
    }
    // Everything else (vt, vn, vp, o, g, s, usemtl, mtllib, l, p, curves...) carries
    // nothing a triangle mesh keeps; OBJ readers conventionally skip what they ignore.
  }
  if (soup.points.empty()) return invalid("OBJ file has no vertices");
  if (soup.polygons.empty()) return invalid("OBJ file has no faces");
  for (size_t f = 0; f < soup.polygons.size(); ++f) {
    for (size_t k = 0; k < soup.polygons[f].size(); ++k) {
      if (soup.polygons[f][k] >= soup.points.size()) {
        return invalid("face " + std::to_string(f + 1) + " (OBJ line " +
                       std::to_string(face_lines[f]) + ") refers to vertex " +
                       std::to_string(written[f][k]) + " of " +
                       std::to_string(soup.points.size()));
      }
    }
  }
  return soup;
}

// -- STL --

// STL stores every triangle's corners separately; corners at exactly the same position
// become one vertex (the bit pattern is the key; -0 and +0 are the same point).
class VertexMerger {
 public:
  explicit VertexMerger(Soup& soup) : soup_(soup) {}
  size_t add(float x, float y, float z) {
    const std::array<uint32_t, 3> key{bits(x), bits(y), bits(z)};
    auto [it, inserted] = index_.emplace(key, soup_.points.size());
    if (inserted) soup_.points.push_back({double(x), double(y), double(z)});
    return it->second;
  }

 private:
  static uint32_t bits(float v) {
    if (v == 0.0f) v = 0.0f;
    uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
  }
  struct Hash {
    size_t operator()(const std::array<uint32_t, 3>& k) const {
      uint64_t h = 1469598103934665603ull;
      for (uint32_t v : k) h = (h ^ v) * 1099511628211ull;
      return size_t(h);
    }
  };
  Soup& soup_;
  std::unordered_map<std::array<uint32_t, 3>, size_t, Hash> index_;
};

constexpr size_t kStlHeaderBytes = 84;  // 80 bytes of anything, uint32 triangle count
constexpr size_t kStlTriangleBytes = 50;  // normal, 3 corners (12 float32), uint16 attribute

uint32_t read_u32_le(const char* p) {
  const auto* b = reinterpret_cast<const unsigned char*>(p);
  return uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
}

float read_f32_le(const char* p) {
  const uint32_t u = read_u32_le(p);
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

Result<Soup> parse_binary_stl(std::string_view bytes) {
  const uint64_t n = read_u32_le(bytes.data() + 80);
  Soup soup;
  VertexMerger merge(soup);
  soup.polygons.reserve(n);
  for (uint64_t t = 0; t < n; ++t) {
    const char* rec = bytes.data() + kStlHeaderBytes + t * kStlTriangleBytes;
    Polygon poly(3);
    for (int c = 0; c < 3; ++c) {
      const char* p = rec + 12 + 12 * c;  // skip the normal (recomputed from the corners)
      const float x = read_f32_le(p), y = read_f32_le(p + 4), z = read_f32_le(p + 8);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        return invalid("STL triangle " + std::to_string(t + 1) + " has a non-finite coordinate");
      }
      poly[c] = merge.add(x, y, z);
    }
    soup.polygons.push_back(std::move(poly));
  }
  if (soup.polygons.empty()) return invalid("STL file has no faces");
  return soup;
}

Result<Soup> parse_ascii_stl(std::string_view bytes) {
  Soup soup;
  VertexMerger merge(soup);
  LineReader lines(bytes);
  std::string_view line;
  std::vector<std::string_view> tok;
  bool in_loop = false, saw_endsolid = false;
  Polygon poly;
  while (lines.next(line)) {
    split(line, tok);
    if (tok.empty()) continue;
    const std::string where = "ASCII STL line " + std::to_string(lines.number()) + ": ";
    const std::string_view key = tok[0];
    if (key == "outer") {
      if (in_loop) return invalid(where + "'outer loop' inside a loop");
      in_loop = true;
      poly.clear();
    } else if (key == "vertex") {
      double v[3];
      if (!in_loop) return invalid(where + "'vertex' outside 'outer loop'");
      if (tok.size() != 4 || !parse_double(tok[1], v[0]) || !parse_double(tok[2], v[1]) ||
          !parse_double(tok[3], v[2])) {
        return invalid(where + "a vertex needs three numbers ('vertex x y z')");
      }
      const float x = float(v[0]), y = float(v[1]), z = float(v[2]);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        return invalid(where + "non-finite vertex coordinate");
      }
      poly.push_back(merge.add(x, y, z));
    } else if (key == "endloop") {
      if (!in_loop) return invalid(where + "'endloop' without 'outer loop'");
      if (poly.size() < 3) return invalid(where + "a facet needs at least three vertices");
      in_loop = false;
      soup.polygons.push_back(poly);
    } else if (key == "endsolid") {
      saw_endsolid = true;
    } else if (key != "solid" && key != "facet" && key != "endfacet") {
      return invalid(where + "unexpected " + quoted(key));
    }
  }
  if (in_loop) return invalid("ASCII STL file ends inside a facet (truncated?)");
  if (soup.polygons.empty()) return invalid("STL file has no faces");
  if (!saw_endsolid) return invalid("ASCII STL file has no 'endsolid' (truncated?)");
  return soup;
}

Result<Soup> parse_stl(std::string_view bytes) {
  // A binary file's size is fixed by its triangle count; that, not a leading "solid",
  // decides the encoding.
  if (bytes.size() >= kStlHeaderBytes) {
    const uint64_t n = read_u32_le(bytes.data() + 80);
    if (kStlHeaderBytes + n * kStlTriangleBytes == bytes.size()) return parse_binary_stl(bytes);
  }
  size_t first = 0;
  while (first < bytes.size() && is_space(bytes[first])) ++first;
  if (bytes.substr(first, 5) == "solid" &&
      (first + 5 == bytes.size() || is_space(bytes[first + 5]))) {
    // Text all the way? A binary file whose header begins with "solid" lands here only
    // when its size is wrong, and then it is truncated rather than ASCII.
    const bool text = std::none_of(bytes.begin(), bytes.end(), [](char c) {
      const auto u = static_cast<unsigned char>(c);
      return u == 0 || (u < 32 && !is_space(c));
    });
    if (text) return parse_ascii_stl(bytes);
  }
  if (bytes.size() < kStlHeaderBytes) {
    return invalid("STL file is " + std::to_string(bytes.size()) +
                   " bytes: too short for a binary STL header (84 bytes) and not ASCII STL");
  }
  const uint64_t n = read_u32_le(bytes.data() + 80);
  return invalid("binary STL size mismatch: its header announces " + std::to_string(n) +
                 " triangles (" + std::to_string(kStlHeaderBytes + n * kStlTriangleBytes) +
                 " bytes) but the file has " + std::to_string(bytes.size()) +
                 " bytes (truncated or not STL)");
}

// -- OFF and PLY: our header check, then CGAL --

// The counts an OFF header announces, checked against what the rest of the file could
// hold (each number needs at least one digit and one separator).
Status check_off_header(std::string_view bytes, size_t& nv, size_t& nf) {
  std::vector<std::string_view> tok;
  std::vector<std::string_view> words;
  LineReader lines(bytes);
  std::string_view line;
  size_t consumed = 0;
  while (words.size() < 4 && lines.next(line)) {
    consumed += line.size() + 1;
    const size_t hash = line.find('#');
    split(line.substr(0, hash), tok);
    words.insert(words.end(), tok.begin(), tok.end());
  }
  if (words.empty()) return invalid("OFF file has no header");
  const std::string_view magic = words[0];
  if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF") {
    return invalid("not an OFF file: it starts with " + quoted(magic, 16) + " instead of 'OFF'");
  }
  if (magic.find_first_of("n4") != std::string_view::npos && magic != "OFF") {
    return invalid("OFF variant " + quoted(magic) + " is not supported (only 3D)");
  }
  if (words.size() < 4) return invalid("OFF header is incomplete: it needs vertex, face and edge counts");
  long long v = -1, f = -1, e = -1;
  if (!parse_int(words[1], v) || !parse_int(words[2], f) || !parse_int(words[3], e) || v < 0 ||
      f < 0 || e < 0) {
    return invalid("OFF header counts must be non-negative integers, got " + quoted(words[1]) + " " +
                   quoted(words[2]) + " " + quoted(words[3]));
  }
  const size_t rest = bytes.size() > consumed ? bytes.size() - consumed : 0;
  // At least "x y z\n" per vertex, "3 a b c\n" per face.
  if (double(v) * 6 + double(f) * 8 > double(rest)) {
    return invalid("OFF header says " + std::to_string(v) + " vertices and " + std::to_string(f) +
                   " faces, but only " + std::to_string(rest) + " bytes follow it (truncated?)");
  }
  nv = size_t(v);
  nf = size_t(f);
  return {};
}

struct PlyHeader {
  bool binary = false;
  size_t vertices = 0, faces = 0;
  size_t header_bytes = 0;
  size_t min_vertex_bytes = 0;  // smallest possible size of one vertex record
  size_t min_face_bytes = 0;
};

size_t ply_type_size(std::string_view t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

Status check_ply_header(std::string_view bytes, PlyHeader& h) {
  if (bytes.size() < 4 || bytes.substr(0, 3) != "ply" || (bytes[3] != '\n' && bytes[3] != '\r')) {
    return invalid("not a PLY file: it does not start with 'ply'");
  }
  const size_t end = bytes.find("end_header");
  if (end == std::string_view::npos) return invalid("PLY header has no 'end_header'");
  size_t after = bytes.find('\n', end);
  after = after == std::string_view::npos ? bytes.size() : after + 1;
  h.header_bytes = after;
  LineReader lines(bytes.substr(0, end));
  std::string_view line;
  std::vector<std::string_view> tok;
  std::string current;
  bool have_format = false, have_vertex = false, have_face = false;
  while (lines.next(line)) {
    split(line, tok);
    if (tok.empty()) continue;
    const std::string where = "PLY header line " + std::to_string(lines.number()) + ": ";
    if (tok[0] == "format") {
      if (tok.size() < 2) return invalid(where + "'format' without an encoding");
      if (tok[1] == "ascii") h.binary = false;
      else if (tok[1] == "binary_little_endian" || tok[1] == "binary_big_endian") h.binary = true;
      else return invalid(where + "unknown encoding " + quoted(tok[1]));
      have_format = true;
    } else if (tok[0] == "element") {
      long long n = -1;
      if (tok.size() != 3 || !parse_int(tok[2], n) || n < 0) {
        return invalid(where + "'element' needs a name and a non-negative count");
      }
      current = std::string(tok[1]);
      if (current == "vertex") { h.vertices = size_t(n); have_vertex = true; }
      if (current == "face") { h.faces = size_t(n); have_face = true; }
    } else if (tok[0] == "property") {
      const bool list = tok.size() >= 2 && tok[1] == "list";
      if (list ? tok.size() != 5 : tok.size() != 3) return invalid(where + "malformed 'property'");
      const size_t size = list ? ply_type_size(tok[2]) : ply_type_size(tok[1]);
      if (size == 0) return invalid(where + "unknown property type");
      // Lists hold at least their count (and a face at least three indices).
      const size_t min_bytes = h.binary ? (list ? size + 3 * ply_type_size(tok[3]) : size)
                                        : (list ? 8 : 2);
      if (current == "vertex") h.min_vertex_bytes += min_bytes;
      if (current == "face") h.min_face_bytes += min_bytes;
    }
  }
  if (!have_format) return invalid("PLY header has no 'format' line");
  if (!have_vertex) return invalid("PLY header declares no 'vertex' element");
  if (!have_face) return invalid("PLY header declares no 'face' element");
  const size_t rest = bytes.size() - h.header_bytes;
  if (double(h.vertices) * double(h.min_vertex_bytes) + double(h.faces) * double(h.min_face_bytes) >
      double(rest)) {
    return invalid("PLY header says " + std::to_string(h.vertices) + " vertices and " +
                   std::to_string(h.faces) + " faces, but only " + std::to_string(rest) +
                   " bytes of data follow it (truncated, or the header is wrong)");
  }
  return {};
}

template <typename Reader>
Result<Soup> read_with_cgal(std::string_view bytes, const char* name, size_t nv, size_t nf,
                            Reader&& reader) {
  std::vector<Point> points;
  std::vector<Polygon> polygons;
  bool ok = false;
  try {
    std::istringstream in{std::string(bytes), std::ios::in | std::ios::binary};
    in.imbue(std::locale::classic());
    ok = reader(in, points, polygons);
  } catch (const std::exception& e) {
    // CGAL's preconditions throw; a damaged file must not take the caller down.
    return invalid(std::string(name) + " file could not be parsed (" + e.what() + ")");
  }
  const std::string counts = std::to_string(nv) + " vertices, " + std::to_string(nf) + " faces";
  if (!ok) return invalid(std::string(name) + " data does not match its header (" + counts + ")");
  if (points.size() != nv || polygons.size() != nf) {
    return invalid(std::string(name) + " file holds " + std::to_string(points.size()) +
                   " vertices and " + std::to_string(polygons.size()) +
                   " faces but its header says " + counts);
  }
  Soup soup;
  soup.points.reserve(points.size());
  for (const Point& p : points) soup.points.push_back({p.x(), p.y(), p.z()});
  soup.polygons = std::move(polygons);
  return soup;
}

Result<Soup> parse_off(std::string_view bytes) {
  size_t nv = 0, nf = 0;
  if (Status s = check_off_header(bytes, nv, nf); !s.ok()) return s;
  return read_with_cgal(bytes, "OFF", nv, nf, [](std::istream& in, auto& points, auto& polygons) {
    return CGAL::IO::read_OFF(in, points, polygons, CGAL::parameters::verbose(false));
  });
}

Result<Soup> parse_ply(std::string_view bytes) {
  PlyHeader h;
  if (Status s = check_ply_header(bytes, h); !s.ok()) return s;
  return read_with_cgal(bytes, "PLY", h.vertices, h.faces,
                        [&](std::istream& in, auto& points, auto& polygons) {
                          if (h.binary) CGAL::IO::set_mode(in, CGAL::IO::BINARY);
                          else CGAL::IO::set_mode(in, CGAL::IO::ASCII);
                          return CGAL::IO::read_PLY(in, points, polygons,
                                                    CGAL::parameters::verbose(false));
                        });
}

// -- validation and triangulation --

// Splits a polygon of more than three corners into triangles. CGAL's hole filling finds
// the minimum-area triangulation of the boundary polyline, which handles non-convex and
// non-planar polygons a fan would fold over; very long polygons (O(n^3) search) and any
// case it cannot solve fall back to a fan.
void triangulate(const Soup& soup, const Polygon& poly, std::vector<glm::uvec3>& out) {
  const size_t n = poly.size();
  if (n <= 64) {
    std::vector<Point> ring;
    ring.reserve(n);
    for (size_t i : poly) ring.emplace_back(soup.points[i][0], soup.points[i][1], soup.points[i][2]);
    std::vector<CGAL::Triple<int, int, int>> tris;
    try {
      CGAL::Polygon_mesh_processing::triangulate_hole_polyline(ring, std::back_inserter(tris));
    } catch (const std::exception&) {
      tris.clear();
    }
    if (tris.size() == n - 2) {
      for (const auto& t : tris) {
        out.emplace_back(poly[size_t(t.first)], poly[size_t(t.second)], poly[size_t(t.third)]);
      }
      return;
    }
  }
  for (size_t i = 1; i + 1 < n; ++i) out.emplace_back(poly[0], poly[i], poly[i + 1]);
}

Result<TriangleMesh> to_mesh(const Soup& soup, const std::string& name) {
  if (soup.points.empty()) return invalid(name + " file has no vertices");
  if (soup.polygons.empty()) return invalid(name + " file has no faces");
  if (soup.points.size() > std::numeric_limits<uint32_t>::max()) {
    return invalid(name + " file has more vertices than 32-bit indices can address");
  }
  TriangleMesh mesh;
  mesh.vertices.reserve(soup.points.size());
  for (size_t i = 0; i < soup.points.size(); ++i) {
    const auto& p = soup.points[i];
    const glm::vec3 v{float(p[0]), float(p[1]), float(p[2])};  // out of float range -> inf
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
      return invalid("vertex " + std::to_string(i) + " has a non-finite coordinate (NaN, "
                     "infinite or beyond float range)");
    }
    mesh.vertices.push_back(v);
  }
  mesh.faces.reserve(soup.polygons.size());
  std::vector<glm::uvec3> tris;
  for (size_t f = 0; f < soup.polygons.size(); ++f) {
    const Polygon& poly = soup.polygons[f];
    if (poly.size() < 3) {
      return invalid("face " + std::to_string(f) + " has " + std::to_string(poly.size()) +
                     " corners (at least 3 needed)");
    }
    for (size_t i : poly) {
      if (i >= soup.points.size()) {
        return invalid("face " + std::to_string(f) + " refers to vertex " + std::to_string(i) +
                       " of " + std::to_string(soup.points.size()));
      }
    }
    tris.clear();
    if (poly.size() == 3) tris.emplace_back(poly[0], poly[1], poly[2]);
    else triangulate(soup, poly, tris);
    for (const glm::uvec3& t : tris) {
      if (t.x == t.y || t.y == t.z || t.x == t.z) continue;  // degenerate by index
      mesh.faces.push_back(t);
    }
  }
  if (mesh.faces.empty()) return invalid(name + " file has no faces that are not degenerate");
  return mesh;
}

std::string lower(std::string_view s) {
  std::string r(s);
  for (char& c : r) c = char(std::tolower(static_cast<unsigned char>(c)));
  return r;
}

}  // namespace

std::string_view format_name(MeshFormat format) {
  switch (format) {
    case MeshFormat::kOff: return "off";
    case MeshFormat::kObj: return "obj";
    case MeshFormat::kPlyAscii: return "ply (ascii)";
    case MeshFormat::kPlyBinary: return "ply (binary)";
    case MeshFormat::kStlAscii: return "stl (ascii)";
    case MeshFormat::kStlBinary: return "stl (binary)";
  }
  return "unknown";
}

Result<MeshFormat> format_from_name(std::string_view file_name) {
  const size_t slash = file_name.find_last_of("/\\");
  const std::string_view base = slash == std::string_view::npos ? file_name : file_name.substr(slash + 1);
  const size_t dot = base.rfind('.');
  if (dot == std::string_view::npos || dot + 1 == base.size()) {
    return invalid("'" + std::string(base) +
                   "' has no extension; use .off, .obj, .ply or .stl (or .df for a distance grid)");
  }
  const std::string ext = lower(base.substr(dot + 1));
  if (ext == "off") return MeshFormat::kOff;
  if (ext == "obj") return MeshFormat::kObj;
  if (ext == "ply") return MeshFormat::kPlyBinary;
  if (ext == "stl") return MeshFormat::kStlBinary;
  return invalid("unknown mesh extension '." + ext +
                 "'; use .off, .obj, .ply or .stl (or .df for a distance grid)");
}

Status check_mesh(const TriangleMesh& mesh) {
  if (mesh.vertices.empty()) return invalid("the mesh has no vertices");
  if (mesh.faces.empty()) return invalid("the mesh has no faces");
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const glm::vec3& v = mesh.vertices[i];
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
      return invalid("vertex " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  const size_t n = mesh.vertices.size();
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.faces[f][k] >= n) {
        return invalid("face " + std::to_string(f) + " refers to vertex " +
                       std::to_string(mesh.faces[f][k]) + " of " + std::to_string(n));
      }
    }
  }
  return {};
}

Result<TriangleMesh> read_mesh(std::string_view bytes, MeshFormat format) {
  const std::string name = upper_name(format);
  if (bytes.empty()) return invalid(name + " file is empty");
  Result<Soup> soup = [&]() -> Result<Soup> {
    switch (format) {
      case MeshFormat::kOff: return parse_off(bytes);
      case MeshFormat::kObj: return parse_obj(bytes);
      case MeshFormat::kPlyAscii: case MeshFormat::kPlyBinary: return parse_ply(bytes);
      case MeshFormat::kStlAscii: case MeshFormat::kStlBinary: return parse_stl(bytes);
    }
    return invalid("unknown format");
  }();
  if (!soup.ok()) return soup.status();
  return to_mesh(soup.value(), name);
}

Result<TriangleMesh> read_mesh_file(const std::string& path) {
  Result<MeshFormat> format = format_from_name(path);
  if (!format.ok()) return format.status();
  std::ifstream in(path, std::ios::binary);
  if (!in) return invalid("cannot open '" + path + "'");
  std::ostringstream all;
  all << in.rdbuf();
  if (in.bad()) return invalid("cannot read '" + path + "'");
  return read_mesh(all.str(), format.value());
}

Result<std::string> write_mesh(const TriangleMesh& mesh, MeshFormat format) {
  if (Status s = check_mesh(mesh); !s.ok()) return s;
  std::vector<Point> points;
  points.reserve(mesh.vertices.size());
  for (const glm::vec3& v : mesh.vertices) points.emplace_back(v.x, v.y, v.z);
  std::vector<std::array<std::size_t, 3>> faces;
  faces.reserve(mesh.faces.size());
  for (const glm::uvec3& f : mesh.faces) faces.push_back({f.x, f.y, f.z});

  std::ostringstream out(std::ios::out | std::ios::binary);
  out.imbue(std::locale::classic());
  // 9 significant digits identify a float exactly, so text files read back bit for bit.
  const auto precision = CGAL::parameters::stream_precision(9);
  bool ok = false;
  try {
    switch (format) {
      case MeshFormat::kOff:
        ok = CGAL::IO::write_OFF(out, points, faces, precision);
        break;
      case MeshFormat::kObj:
        ok = CGAL::IO::write_OBJ(out, points, faces, precision);
        break;
      case MeshFormat::kPlyAscii:
      case MeshFormat::kPlyBinary:
        CGAL::IO::set_mode(out, format == MeshFormat::kPlyBinary ? CGAL::IO::BINARY : CGAL::IO::ASCII);
        ok = CGAL::IO::write_PLY(out, points, faces, precision);
        break;
      case MeshFormat::kStlAscii:
      case MeshFormat::kStlBinary:
        CGAL::IO::set_mode(out, format == MeshFormat::kStlBinary ? CGAL::IO::BINARY : CGAL::IO::ASCII);
        ok = CGAL::IO::write_STL(out, points, faces, precision);
        break;
    }
  } catch (const std::exception& e) {
    return invalid(std::string("writing ") + std::string(format_name(format)) + " failed: " + e.what());
  }
  if (!ok) return invalid(std::string("writing ") + std::string(format_name(format)) + " failed");
  return out.str();
}

Status write_mesh_file(const TriangleMesh& mesh, const std::string& path, MeshFormat format) {
  Result<std::string> bytes = write_mesh(mesh, format);
  if (!bytes.ok()) return bytes.status();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return invalid("cannot create '" + path + "'");
  out.write(bytes.value().data(), std::streamsize(bytes.value().size()));
  out.close();
  if (!out) return invalid("cannot write '" + path + "'");
  return {};
}

}  // namespace dfm::mesh
