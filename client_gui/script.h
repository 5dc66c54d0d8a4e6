// The scripted test input mode (`dfm-gui --script FILE`): one command per line, executed in
// order by ScriptRunner on the UI thread. Mouse commands become the same input events as
// GLFW's callbacks and go through the same code path (InputRouter). The format is in
// client_gui/README.md ("Scripts").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dfm::gui {

enum class ScriptOp {
  kNone,       // blank line or comment
  kWaitFrame,  // wait_frame [TIMEOUT_MS]: the next frame that arrives after this line
  kWaitIdle,   // wait_idle [TIMEOUT_MS]: nothing in flight and the frame shows it all
  kWaitLink,   // wait_link connected|connecting|disconnected [TIMEOUT_MS]: the link's state
  kWaitScene,  // wait_scene REVISION [TIMEOUT_MS]: scene events up to REVISION applied
  kWaitShader, // wait_shader custom|generated [TIMEOUT_MS]: which shader the GUI knows serves
  kWaitWarning,// wait_warning [TIMEOUT_MS]: the custom-shader warning is on screen
  kWaitJob,    // wait_job [TIMEOUT_MS]: the Meshes page's job has finished
  kClick,      // click X Y [left|right|middle]
  kDown,       // down X Y [button]
  kUp,         // up X Y [button]
  kMove,       // move X Y
  kDrag,       // drag X0 Y0 X1 Y1 STEPS [button]: press, STEPS moves, release
  kScroll,     // scroll X Y STEPS (positive: zoom in)
  kKey,        // key CHORD, e.g. W, ctrl+z, ctrl+shift+z, delete, f
  kKeyDown,    // key_down CHORD / key_up CHORD: hold a modifier (ctrl) across commands
  kKeyUp,
  kScreenshot, // screenshot PATH.png: the whole window, as drawn
  kSleep,      // sleep MS (a pause for a human watching; tests wait on the wait_* commands)
  kCoords,     // coords frame|window: the space of the X Y numbers that follow
  kLayout,     // layout single|dual|quad: as the tool bar's layout buttons
  kPage,       // page viewport|scene|...|materials: show a settings page (done once drawn)
  kPrint,      // print: one line of state (viewer id, size, mode, selection) on stdout
  kQuit,       // quit
  kUiClick,    // ui_click X Y: a left click on the panels' widgets at window pixel X Y
               // (done once the widgets have seen the release)
  kUiDrag,     // ui_drag X1 Y1 X2 Y2 [STEPS]: a left drag that ImGui sees, window pixels
  kUiPress,    // ui_press NAME: a ui_click at the centre of the named widget (Panels::ui_items),
               // once it is drawn
  kUiWhere,    // ui_where NAME: prints "item NAME X0 Y0 X1 Y1" (window pixels) once drawn
  kUiSet,      // ui_set NAME TEXT: sets a named text field of an open dialog (TEXT may be empty)
  kWaitActivity,  // wait_activity PREFIX [TIMEOUT_MS]: the status bar's activity starts with
                  // PREFIX (idle, compiling, rendering, ...)
};

enum class MouseButton { kLeft = 0, kRight = 1, kMiddle = 2 };

struct KeyChord {
  int key = 0;   // a GLFW_KEY_* code
  int mods = 0;  // GLFW_MOD_* bits
};

struct ScriptCommand {
  ScriptOp op = ScriptOp::kNone;
  std::vector<float> numbers;  // coordinates, steps, milliseconds
  MouseButton button = MouseButton::kLeft;
  KeyChord chord;
  std::string text;            // path, coordinate space, page, link state, shader
  uint64_t revision = 0;       // wait_scene
  std::vector<std::string> words;  // ui_set: the text
  std::string line;            // as written, for the acknowledgement
};

// A command whose number, when given, is its timeout in milliseconds.
bool is_wait(ScriptOp op);

// Parses one line; false with the reason for a malformed one.
bool parse_script_line(const std::string& line, ScriptCommand* out, std::string* error);

// "ctrl+shift+z" -> GLFW_KEY_Z with GLFW_MOD_CONTROL | GLFW_MOD_SHIFT.
bool parse_key_chord(const std::string& text, KeyChord* out);

}  // namespace dfm::gui
