// Input events of the modeling view in window pixels: what GLFW's callbacks deliver and
// what the script runner injects, so both take the same path (App::dispatch).
#pragma once

#include <glm/glm.hpp>

#include "script.h"

namespace dfm::gui {

struct InputEvent {
  enum class Type { kButton, kMove, kScroll, kKey };
  Type type = Type::kMove;
  glm::vec2 pos{0.0f};       // window pixels (kButton, kMove, kScroll)
  MouseButton button = MouseButton::kLeft;
  bool press = false;        // kButton, kKey
  float scroll = 0.0f;       // wheel steps, positive away from the user (zoom in)
  int key = 0;               // GLFW_KEY_*
  int mods = 0;              // GLFW_MOD_*
  bool scripted = false;     // injected by --script (ImGui never saw it)
};

}  // namespace dfm::gui
