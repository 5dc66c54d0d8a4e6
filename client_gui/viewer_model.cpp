#include "viewer_model.h"

#include <algorithm>

namespace dfm::gui {
namespace {
constexpr int kDefaultCameras = 4;  // Main Perspective, Front, Left, Top
}

void ViewerModel::adopt(const v1::ViewerState& state, bool keep_local) {
  viewer_id = state.viewer_id();
  if (!keep_local || cameras.empty()) {
    cameras.assign(state.cameras().begin(), state.cameras().end());
    for (int i = 0; i < kMaxCells; ++i) cell_camera[size_t(i)] = std::min(i, int(cameras.size()) - 1);
    layout = state.layout();
    mode = state.mode();
    overlays = state.overlays();
    split_x = state.split_x() > 0.0f ? state.split_x() : 0.5f;
    split_y = state.split_y() > 0.0f ? state.split_y() : 0.5f;
    quality = state.quality();
    const int modes = state.view_modes_size();
    for (int i = 0; i < kMaxCells; ++i)
      cell_view_mode[size_t(i)] = modes ? state.view_modes(std::min(i, modes - 1)) : v1::VIEW_SHADED;
  }
  take_server_state(state);
  // A new viewer starts its revisions afresh.
  state_revision = state.state_revision();
}

void ViewerModel::take_server_state(const v1::ViewerState& state) {
  selected = state.selected();
  hovered = state.hovered();
  active = state.active();
  state_revision = std::max(state_revision, state.state_revision());
}

v1::Camera* ViewerModel::cell_camera_ptr(int cell) {
  if (cameras.empty()) return nullptr;
  cell = std::clamp(cell, 0, kMaxCells - 1);
  const int index = std::clamp(cell_camera[size_t(cell)], 0, int(cameras.size()) - 1);
  return &cameras[size_t(index)];
}

std::vector<v1::Camera> ViewerModel::cell_cameras() const {
  std::vector<v1::Camera> out;
  if (cameras.empty()) return out;
  for (int i = 0; i < kMaxCells; ++i)
    out.push_back(cameras[size_t(std::clamp(cell_camera[size_t(i)], 0, int(cameras.size()) - 1))]);
  return out;
}

int ViewerModel::add_camera() {
  const v1::Camera* base = cell_camera_ptr(active_cell);
  v1::Camera c = base ? *base : v1::Camera();
  // A copy of a fixed camera becomes a free perspective one: that is what extra cameras
  // are for (saving and restoring a view, §5.3.1).
  c.set_projection(v1::Camera::PERSPECTIVE);
  int n = 1;
  for (;; ++n) {
    const std::string name = "Camera " + std::to_string(n);
    if (std::none_of(cameras.begin(), cameras.end(),
                     [&](const v1::Camera& k) { return k.name() == name; }))
      break;
  }
  c.set_name("Camera " + std::to_string(n));
  cameras.push_back(c);
  return int(cameras.size()) - 1;
}

bool ViewerModel::remove_camera(int index) {
  if (index < kDefaultCameras || index >= int(cameras.size())) return false;
  cameras.erase(cameras.begin() + index);
  for (int& c : cell_camera) {
    if (c == index) c = 0;
    else if (c > index) --c;
  }
  return true;
}

}  // namespace dfm::gui
