#include "scene/distance_slice.h"

#include <algorithm>
#include <cmath>

namespace dfm::scene {

std::vector<glm::vec3> slice_points(const SliceSpec& s) {
  std::vector<glm::vec3> out;
  out.reserve(size_t(s.width) * size_t(s.height));
  for (int j = 0; j < s.height; ++j) {
    const float b = 1.0f - 2.0f * (float(j) + 0.5f) / float(s.height);
    for (int i = 0; i < s.width; ++i) {
      const float a = 2.0f * (float(i) + 0.5f) / float(s.width) - 1.0f;
      out.push_back(s.origin + s.u * a + s.v * b);
    }
  }
  return out;
}

namespace {

glm::u8vec3 to8(glm::vec3 c) {
  c = glm::clamp(c, glm::vec3(0.0f), glm::vec3(1.0f)) * 255.0f + 0.5f;
  return glm::u8vec3(uint8_t(c.r), uint8_t(c.g), uint8_t(c.b));
}

// Red outside, blue inside, strongest at the surface and fading to white at `range`.
glm::vec3 inside_outside(float d, float range) {
  const float t = std::clamp(std::abs(d) / range, 0.0f, 1.0f);
  const glm::vec3 strong = d >= 0.0f ? glm::vec3(0.85f, 0.15f, 0.1f) : glm::vec3(0.1f, 0.25f, 0.85f);
  return glm::mix(strong, glm::vec3(1.0f), t);
}

}  // namespace

glm::u8vec3 slice_color(const SliceSpec& s, float d) {
  const float spacing = s.contour_spacing > 0.0f ? s.contour_spacing : 0.25f;
  const float range = s.range > 0.0f ? s.range : 2.0f;
  switch (s.transfer) {
    case SliceTransfer::kIsocontours: {
      // Grey by distance, a dark line where d crosses a multiple of the spacing, black at
      // the surface (d = 0). Lines are about a sample wide: an exact field changes by at
      // most one sample spacing from one sample to the next.
      const float sample = std::max(2.0f * glm::length(s.u) / float(std::max(s.width, 1)),
                                    2.0f * glm::length(s.v) / float(std::max(s.height, 1)));
      const float half_line = std::max(0.05f * spacing, 0.5f * sample);
      const float grey = 0.35f + 0.6f * std::clamp(std::abs(d) / range, 0.0f, 1.0f);
      const float k = d / spacing;
      const float to_line = std::abs(k - std::round(k)) * spacing;
      if (std::abs(d) < half_line) return to8(glm::vec3(0.0f));
      if (to_line < half_line) return to8(glm::vec3(grey * 0.35f));
      return to8(glm::vec3(grey));
    }
    case SliceTransfer::kInsideOutside:
      return to8(inside_outside(d, range));
    case SliceTransfer::kStepped: {
      // The band's distance: the whole band shows one colour.
      const float band = (std::floor(std::abs(d) / spacing) + 0.5f) * spacing;
      return to8(inside_outside(d >= 0.0f ? band : -band, range));
    }
    case SliceTransfer::kNone:
      break;
  }
  return to8(glm::vec3(0.0f));
}

std::vector<uint8_t> slice_image(const SliceSpec& s, const std::vector<float>& distances) {
  std::vector<uint8_t> rgb(distances.size() * 3);
  for (size_t i = 0; i < distances.size(); ++i) {
    const glm::u8vec3 c = slice_color(s, distances[i]);
    rgb[3 * i] = c.r;
    rgb[3 * i + 1] = c.g;
    rgb[3 * i + 2] = c.b;
  }
  return rgb;
}

std::vector<glm::vec3> slice_vertex_points(const SliceSpec& s) {
  std::vector<glm::vec3> out;
  if (s.width < 2 || s.height < 2) return out;
  out.reserve(size_t(s.width) * size_t(s.height));
  for (int j = 0; j < s.height; ++j) {
    const float b = 1.0f - 2.0f * float(j) / float(s.height - 1);
    for (int i = 0; i < s.width; ++i) {
      const float a = 2.0f * float(i) / float(s.width - 1) - 1.0f;
      out.push_back(s.origin + a * s.u + b * s.v);
    }
  }
  return out;
}

OverlayDraw build_slice_overlay(const SliceSpec& spec, const std::vector<float>& distances,
                                const Camera& camera, int width, int height) {
  OverlayDraw draw;
  draw.camera = camera;
  draw.viewport[2] = width;
  draw.viewport[3] = height;
  draw.depth_test = true;
  draw.blend = true;
  const int nx = spec.width, ny = spec.height;
  if (nx < 2 || ny < 2 || distances.size() != size_t(nx) * size_t(ny)) return draw;
  const std::vector<glm::vec3> points = slice_vertex_points(spec);
  // Through the transfer function, then translucent so the scene shows through.
  std::vector<uint32_t> colors(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const glm::u8vec3 c = slice_color(spec, distances[i]);
    colors[i] = rgba(c.r / 255.0f, c.g / 255.0f, c.b / 255.0f, 0.7f);
  }
  draw.triangles.reserve(size_t(nx - 1) * size_t(ny - 1) * 6 + 24);
  auto vertex = [&](int x, int y) {
    const size_t i = size_t(y) * size_t(nx) + size_t(x);
    return OverlayVertex{points[i], colors[i], 0};
  };
  for (int y = 0; y + 1 < ny; ++y) {
    for (int x = 0; x + 1 < nx; ++x) {
      const OverlayVertex a = vertex(x, y), b = vertex(x + 1, y), c = vertex(x + 1, y + 1),
                          d = vertex(x, y + 1);
      draw.triangles.insert(draw.triangles.end(), {a, b, c, a, c, d});
    }
  }
  const glm::vec3 corners[4] = {spec.origin - spec.u + spec.v, spec.origin + spec.u + spec.v,
                                spec.origin + spec.u - spec.v, spec.origin - spec.u - spec.v};
  for (int k = 0; k < 4; ++k) {
    add_line(draw, corners[k], corners[(k + 1) % 4], 2.0f, rgba(1, 1, 1, 0.9f), 0, height);
  }
  return draw;
}

}  // namespace dfm::scene
