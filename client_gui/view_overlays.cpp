// What dfm-gui draws over the streamed frame and says about it (app.h): the cells' camera
// names, the point lights as gizmos to drag, and the status bar's activity in place of
// the frame rate when frames do not flow.
#include <imgui.h>

#include <cmath>
#include <cstdio>

#include "app.h"
#include "camera_math.h"

namespace dfm::gui {
namespace {

ImVec2 im(glm::vec2 v) { return ImVec2(v.x, v.y); }

}  // namespace

void App::draw_cell_labels(const std::vector<CellRect>& cells, const FrameMapping& m) {
  // Which camera each cell shows ("Top", "Front", "Left", "Main Perspective", or a camera
  // the user added), in its top-left corner on a dark plate so it reads on any scene.
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  const std::vector<v1::Camera> cameras = viewer_.cell_cameras();
  cell_labels_.clear();
  for (size_t i = 0; i < cells.size(); ++i) {
    std::string label = i < cameras.size() ? cameras[i].name() : "";
    if (label.empty()) label = "Viewport " + std::to_string(i + 1);
    if (i < cameras.size()) {
      const bool ortho = cameras[i].projection() == v1::Camera::ORTHOGRAPHIC;
      if (ortho && label.find("rtho") == std::string::npos) label += " (ortho)";
    }
    cell_labels_.push_back(label);
    const glm::vec2 a = m.to_window({float(cells[i].x), float(cells[i].y)});
    const ImVec2 size = ImGui::CalcTextSize(label.c_str());
    const ImVec2 at(a.x + 6.0f, a.y + 4.0f);
    dl->AddRectFilled(ImVec2(at.x - 4.0f, at.y - 2.0f), ImVec2(at.x + size.x + 4.0f, at.y + size.y + 2.0f),
                      IM_COL32(0, 0, 0, 190), 3.0f);
    dl->AddText(at, int(i) == viewer_.active_cell ? IM_COL32(170, 210, 255, 255) : IM_COL32(235, 235, 235, 255),
                label.c_str());
  }
}

void App::draw_light_gizmos(const std::vector<CellRect>& cells, const FrameMapping& m) {
  gizmos_.clear();
  const v1::Node* lighting = scene_.find(kLightingId);
  if (!lighting || viewer_.overlays.hide_manipulators()) return;
  const std::vector<v1::Camera> cameras = viewer_.cell_cameras();
  ImDrawList* dl = ImGui::GetBackgroundDrawList();
  const glm::vec2 mouse(ImGui::GetIO().MousePos.x, ImGui::GetIO().MousePos.y);
  for (uint32_t child : lighting->children()) {
    const v1::Node* light = scene_.find(child);
    const v1::KindSpec* kind = light ? catalogue_.find(light->kind()) : nullptr;
    if (!kind || kind->category() != v1::NODE_CATEGORY_LIGHT) continue;
    const v1::Param* pos = scene_.param(child, "position");
    if (!pos || pos->value_size() != 3) continue;
    const glm::vec3 p(pos->value(0), pos->value(1), pos->value(2));
    for (size_t c = 0; c < cells.size() && c < cameras.size(); ++c) {
      glm::vec2 px;
      if (!project_to_cell(cameras[c], p, cells[c].w, cells[c].h, &px)) continue;
      if (px.x < 0 || px.y < 0 || px.x >= float(cells[c].w) || px.y >= float(cells[c].h)) continue;
      const glm::vec2 w = m.to_window({float(cells[c].x) + px.x + 0.5f, float(cells[c].y) + px.y + 0.5f});
      gizmos_.push_back({child, int(c), w});
      const bool hot = light_drag_.id == child || glm::length(mouse - w) <= 10.0f;
      const ImU32 sun = hot ? IM_COL32(255, 245, 170, 255) : IM_COL32(255, 205, 60, 255);
      for (int r = 0; r < 8; ++r) {
        const float a = float(r) * 0.78539816f;
        const glm::vec2 d(std::cos(a), std::sin(a));
        dl->AddLine(im(w + d * 8.0f), im(w + d * 12.0f), IM_COL32(30, 25, 10, 255), 3.0f);
        dl->AddLine(im(w + d * 8.0f), im(w + d * 12.0f), sun, 1.5f);
      }
      dl->AddCircleFilled(im(w), 6.0f, sun, 16);
      dl->AddCircle(im(w), 6.0f, IM_COL32(30, 25, 10, 255), 16, 1.5f);
      if (hot) dl->AddText(im(w + glm::vec2(14.0f, -7.0f)), IM_COL32(255, 245, 170, 255), light->name().c_str());
    }
  }
}

bool App::begin_light_drag(const InputEvent& e) {
  for (auto it = gizmos_.rbegin(); it != gizmos_.rend(); ++it) {  // the one drawn on top
    if (glm::length(e.pos - it->window) > 10.0f) continue;
    const v1::Param* pos = scene_.param(it->id, "position");
    const v1::Node* light = scene_.find(it->id);
    if (!pos || pos->value_size() != 3 || !light) return false;
    light_drag_ = LightDrag{it->id, it->cell, e.pos, glm::vec3(pos->value(0), pos->value(1), pos->value(2)), false};
    commands_.begin_group("Move " + light->name());
    return true;
  }
  return false;
}

void App::drag_light(glm::vec2 window, bool final) {
  const FrameMapping& m = controller_.mapping();
  const std::vector<CellRect> cells =
      layout_rects(viewer_.layout, m.frame_width, m.frame_height, viewer_.split_x, viewer_.split_y);
  const std::vector<v1::Camera> cameras = viewer_.cell_cameras();
  const size_t c = size_t(light_drag_.cell);
  if (c < cells.size() && c < cameras.size() && m.valid()) {
    // Window pixels to frame pixels: the letterbox's scale.
    const glm::vec2 delta = (window - light_drag_.start) * (float(m.frame_width) / m.image.w);
    if (glm::length(delta) > 0.0f || light_drag_.moved) {
      const glm::vec3 p = move_in_view_plane(cameras[c], light_drag_.from, delta, cells[c].h);
      commands_.set_param(light_drag_.id, "position", {p.x, p.y, p.z}, !final);
      light_drag_.moved = true;
    }
  }
  if (final) {
    commands_.end_group();
    light_drag_ = LightDrag{};
  }
}

std::string App::compute_activity(Clock::time_point now) {
  char buf[128];
  // A mesh job outlasts any frame: say how far it is.
  if (const MeshJob* job = panels_.mesh_job(); job && job->state().running) {
    std::snprintf(buf, sizeof buf, "%s %.0f%%", job->state().stage.c_str(), job->state().progress * 100.0);
    return buf;
  }
  if (connection_->status().state != LinkState::kConnected || viewer_.viewer_id == 0) {
    waiting_ = false;
    return "no frames";  // the link's state beside it says why
  }
  if (!have_frame_) return "waiting for the first frame";
  const double since_frame = std::chrono::duration<double>(now - last_frame_at_).count();
  if (!frame_current() && shown_.program_error().empty()) {
    if (since_frame < 0.25) return "";  // frames flow (a drag): the frame rate says it
    if (!waiting_) waiting_since_ = now;
    waiting_ = true;
    const double waited = std::chrono::duration<double>(now - waiting_since_).count();
    const bool compiling = topology_revision_ > shown_.scene_revision();
    std::snprintf(buf, sizeof buf, "%s... %.1f s", compiling ? "compiling" : "rendering", waited);
    return buf;
  }
  waiting_ = false;
  if (since_frame < 1.0) return "";
  std::snprintf(buf, sizeof buf, "idle - last frame %.0f ms", stats_.render_ms);
  return buf;
}

}  // namespace dfm::gui
