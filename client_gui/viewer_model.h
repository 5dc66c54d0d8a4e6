// The GUI's side of its viewer (dfm.proto ViewerState): the cameras it keeps, which camera
// each layout cell shows, layout, mode, overlays and selection. The client is the author of
// cameras, layout, mode and overlays (it sends them); the server is the author of the
// selection and the state revision (Pick with select, deletes), taken from its answers.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "dfm.pb.h"

namespace dfm::gui {

struct ViewerModel {
  static constexpr int kMaxCells = 4;

  uint32_t viewer_id = 0;
  // Every camera the user can pick for a cell (§5.3.1): the server's four defaults first,
  // then the ones added with "Add camera". Cells may share one (§5.3.2).
  std::vector<v1::Camera> cameras;
  std::array<int, kMaxCells> cell_camera{{0, 1, 2, 3}};
  int active_cell = 0;  // the viewport the settings page and F act on
  v1::Layout layout = v1::LAYOUT_SINGLE;
  v1::ViewerMode mode = v1::MODE_CAMERA;
  v1::ViewerOverlays overlays;
  // What each cell shows (§5.3.2: a viewport setting, like its camera); sent as
  // UpdateViewer view_modes, one entry per cell.
  std::array<v1::ViewMode, kMaxCells> cell_view_mode{
      {v1::VIEW_SHADED, v1::VIEW_SHADED, v1::VIEW_SHADED, v1::VIEW_SHADED}};
  v1::ViewerQuality quality;  // as opened; the GUI changes only supersample (anti-aliasing)
  uint32_t selected = 0;
  v1::ManipulatorHandle hovered = v1::HANDLE_NONE;
  v1::ManipulatorHandle active = v1::HANDLE_NONE;
  int width = 0, height = 0;  // the size last asked for
  float split_x = 0.5f, split_y = 0.5f;  // where dual/quad cells divide (dfm.proto)
  uint64_t state_revision = 0;  // newest the server reported

  // Takes what a freshly opened viewer reports. `keep_local`: a reconnect keeps the
  // client's cameras and settings (and sends them) instead of the server's defaults.
  void adopt(const v1::ViewerState& state, bool keep_local);
  // Selection, highlight and revision from any ViewerState answer.
  void take_server_state(const v1::ViewerState& state);

  // The camera shown in `cell` (clamped); never null once cameras is non-empty.
  v1::Camera* cell_camera_ptr(int cell);
  // The list UpdateViewer.set_cameras sends: one entry per cell, cell i -> cameras[i].
  std::vector<v1::Camera> cell_cameras() const;
  // Adds a perspective copy of the active cell's camera named "Camera N"; its index.
  int add_camera();
  // Removes a camera the user added (the four defaults stay); cells that showed it show
  // the main perspective camera. False for a default or an unknown index.
  bool remove_camera(int index);
};

}  // namespace dfm::gui
