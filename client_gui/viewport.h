// Where the streamed frame sits in the window and which layout cell a pixel belongs to.
// Two coordinate systems meet here: window pixels (GLFW's cursor, ImGui) and frame pixels
// (the viewer's full-size frame, origin top-left, what Pick and Manipulate take).
#pragma once

#include <vector>

#include <glm/glm.hpp>

#include "dfm.pb.h"

namespace dfm::gui {

struct Rect {
  float x = 0, y = 0, w = 0, h = 0;
  bool contains(glm::vec2 p) const { return p.x >= x && p.y >= y && p.x < x + w && p.y < y + h; }
  bool operator==(const Rect& o) const { return x == o.x && y == o.y && w == o.w && h == o.h; }
};

struct CellRect {
  int x = 0, y = 0, w = 0, h = 0;
};

// How many cells (and so cameras) a layout shows: the server's layout_cell_count.
int layout_cell_count(v1::Layout layout);

// The cells of a layout in a width x height frame, in camera order, divided at split_x of
// the width and split_y of the height, the remainder to the right and bottom cells: the
// rectangles of the server's layout_rects (server/rpc/viewer_session.h), so a click lands
// in the cell the server drew.
std::vector<CellRect> layout_rects(v1::Layout layout, int width, int height,
                                   float split_x = 0.5f, float split_y = 0.5f);

// The index of the cell holding frame pixel p, or -1 outside the frame.
int cell_at(const std::vector<CellRect>& cells, glm::vec2 p);

// The largest rectangle of the frame's aspect ratio centred in `view` (letterboxing): a
// frame that does not yet match the view's size (the server follows set_size with a
// delay) is shown undistorted.
Rect letterbox(const Rect& view, int frame_width, int frame_height);

// Maps between window pixels and frame pixels through the letterboxed image rectangle.
// Frame pixel (i, j) covers window area [i, i+1) scaled; no half-pixel shift, so the two
// functions are exact inverses.
struct FrameMapping {
  Rect image;              // in window pixels
  int frame_width = 0;     // the viewer's full size
  int frame_height = 0;
  bool valid() const { return image.w > 0 && image.h > 0 && frame_width > 0 && frame_height > 0; }
  glm::vec2 to_frame(glm::vec2 window) const;
  glm::vec2 to_window(glm::vec2 frame) const;
};

}  // namespace dfm::gui
