#include "viewport.h"

#include <algorithm>

namespace dfm::gui {

int layout_cell_count(v1::Layout layout) {
  switch (layout) {
    case v1::LAYOUT_DUAL: return 2;
    case v1::LAYOUT_QUAD: return 4;
    default: return 1;
  }
}

std::vector<CellRect> layout_rects(v1::Layout layout, int width, int height, float split_x,
                                   float split_y) {
  const int hw = std::clamp(int(float(width) * split_x), 1, std::max(1, width - 1));
  const int hh = std::clamp(int(float(height) * split_y), 1, std::max(1, height - 1));
  switch (layout) {
    case v1::LAYOUT_DUAL: return {{0, 0, hw, height}, {hw, 0, std::max(1, width - hw), height}};
    case v1::LAYOUT_QUAD: {
      const int rw = std::max(1, width - hw), rh = std::max(1, height - hh);
      return {{0, 0, hw, hh}, {hw, 0, rw, hh}, {0, hh, hw, rh}, {hw, hh, rw, rh}};
    }
    default: return {{0, 0, width, height}};
  }
}

int cell_at(const std::vector<CellRect>& cells, glm::vec2 p) {
  for (size_t i = 0; i < cells.size(); ++i) {
    const CellRect& c = cells[i];
    if (p.x >= float(c.x) && p.y >= float(c.y) && p.x < float(c.x + c.w) && p.y < float(c.y + c.h))
      return int(i);
  }
  return -1;
}

Rect letterbox(const Rect& view, int frame_width, int frame_height) {
  if (frame_width <= 0 || frame_height <= 0 || view.w <= 0 || view.h <= 0) return view;
  const float scale = std::min(view.w / float(frame_width), view.h / float(frame_height));
  const float w = float(frame_width) * scale, h = float(frame_height) * scale;
  return {view.x + 0.5f * (view.w - w), view.y + 0.5f * (view.h - h), w, h};
}

glm::vec2 FrameMapping::to_frame(glm::vec2 window) const {
  return {(window.x - image.x) * float(frame_width) / image.w,
          (window.y - image.y) * float(frame_height) / image.h};
}

glm::vec2 FrameMapping::to_window(glm::vec2 frame) const {
  return {image.x + frame.x * image.w / float(frame_width),
          image.y + frame.y * image.h / float(frame_height)};
}

}  // namespace dfm::gui
