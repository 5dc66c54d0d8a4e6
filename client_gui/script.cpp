#include "script.h"

#include <GLFW/glfw3.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <map>
#include <sstream>

namespace dfm::gui {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

bool parse_float(const std::string& s, float* out) {
  // strtof of the C locale: the GUI never calls setlocale, so "1.5" means 1.5.
  char* end = nullptr;
  *out = std::strtof(s.c_str(), &end);
  return end && *end == '\0' && !s.empty();
}

bool parse_button(const std::string& s, MouseButton* out) {
  const std::string b = lower(s);
  if (b == "left") *out = MouseButton::kLeft;
  else if (b == "right") *out = MouseButton::kRight;
  else if (b == "middle") *out = MouseButton::kMiddle;
  else return false;
  return true;
}

int key_code(const std::string& name) {
  static const std::map<std::string, int> kNamed = {
      {"delete", GLFW_KEY_DELETE}, {"escape", GLFW_KEY_ESCAPE}, {"esc", GLFW_KEY_ESCAPE},
      {"enter", GLFW_KEY_ENTER},   {"space", GLFW_KEY_SPACE},   {"tab", GLFW_KEY_TAB},
      {"backspace", GLFW_KEY_BACKSPACE}, {"ctrl", GLFW_KEY_LEFT_CONTROL},
      {"shift", GLFW_KEY_LEFT_SHIFT}, {"alt", GLFW_KEY_LEFT_ALT}};
  if (name.size() == 1) {
    const char c = char(std::toupper(static_cast<unsigned char>(name[0])));
    if (c >= 'A' && c <= 'Z') return GLFW_KEY_A + (c - 'A');
    if (c >= '0' && c <= '9') return GLFW_KEY_0 + (c - '0');
  }
  const auto it = kNamed.find(name);
  return it == kNamed.end() ? 0 : it->second;
}

}  // namespace

bool is_wait(ScriptOp op) {
  switch (op) {
    case ScriptOp::kWaitFrame: case ScriptOp::kWaitIdle: case ScriptOp::kWaitLink:
    case ScriptOp::kWaitScene: case ScriptOp::kWaitShader: case ScriptOp::kWaitWarning:
    case ScriptOp::kWaitJob: case ScriptOp::kWaitActivity:
      return true;
    default:
      return false;
  }
}

bool parse_key_chord(const std::string& text, KeyChord* out) {
  KeyChord chord;
  std::string rest = lower(text);
  for (;;) {
    const size_t plus = rest.find('+');
    if (plus == std::string::npos || plus + 1 >= rest.size()) break;
    const std::string mod = rest.substr(0, plus);
    if (mod == "ctrl" || mod == "control") chord.mods |= GLFW_MOD_CONTROL;
    else if (mod == "shift") chord.mods |= GLFW_MOD_SHIFT;
    else if (mod == "alt") chord.mods |= GLFW_MOD_ALT;
    else return false;
    rest = rest.substr(plus + 1);
  }
  chord.key = key_code(rest);
  if (!chord.key) return false;
  *out = chord;
  return true;
}

bool parse_script_line(const std::string& line, ScriptCommand* out, std::string* error) {
  ScriptCommand cmd;
  cmd.line = line;
  while (!cmd.line.empty() && (cmd.line.back() == '\r' || cmd.line.back() == ' '))
    cmd.line.pop_back();
  std::istringstream in(cmd.line);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  if (words.empty() || words[0][0] == '#') {
    *out = cmd;
    return true;
  }
  const std::string op = lower(words[0]);
  struct Shape {
    ScriptOp op;
    size_t min_numbers, max_numbers;
    bool button, chord, text;
  };
  static const std::map<std::string, Shape> kOps = {
      {"wait_frame", {ScriptOp::kWaitFrame, 0, 1, false, false, false}},
      {"wait_idle", {ScriptOp::kWaitIdle, 0, 1, false, false, false}},
      {"wait_link", {ScriptOp::kWaitLink, 0, 1, false, false, true}},
      {"wait_scene", {ScriptOp::kWaitScene, 0, 1, false, false, true}},
      {"wait_shader", {ScriptOp::kWaitShader, 0, 1, false, false, true}},
      {"wait_warning", {ScriptOp::kWaitWarning, 0, 1, false, false, false}},
      {"wait_job", {ScriptOp::kWaitJob, 0, 1, false, false, false}},
      {"click", {ScriptOp::kClick, 2, 2, true, false, false}},
      {"down", {ScriptOp::kDown, 2, 2, true, false, false}},
      {"up", {ScriptOp::kUp, 2, 2, true, false, false}},
      {"move", {ScriptOp::kMove, 2, 2, false, false, false}},
      {"drag", {ScriptOp::kDrag, 5, 5, true, false, false}},
      {"scroll", {ScriptOp::kScroll, 3, 3, false, false, false}},
      {"key", {ScriptOp::kKey, 0, 0, false, true, false}},
      {"key_down", {ScriptOp::kKeyDown, 0, 0, false, true, false}},
      {"key_up", {ScriptOp::kKeyUp, 0, 0, false, true, false}},
      {"screenshot", {ScriptOp::kScreenshot, 0, 0, false, false, true}},
      {"sleep", {ScriptOp::kSleep, 1, 1, false, false, false}},
      {"coords", {ScriptOp::kCoords, 0, 0, false, false, true}},
      {"layout", {ScriptOp::kLayout, 0, 0, false, false, true}},
      {"page", {ScriptOp::kPage, 0, 0, false, false, true}},
      {"print", {ScriptOp::kPrint, 0, 0, false, false, false}},
      {"quit", {ScriptOp::kQuit, 0, 0, false, false, false}},
      {"ui_click", {ScriptOp::kUiClick, 2, 2, false, false, false}},
      {"ui_drag", {ScriptOp::kUiDrag, 4, 5, false, false, false}},
      {"wait_activity", {ScriptOp::kWaitActivity, 0, 1, false, false, true}},
  };
  if (op == "ui_press" || op == "ui_where") {
    // The widget's name is the rest of the line ("Add checkerboard", "page:Ray Marching").
    std::string rest = line.substr(line.find(words[0]) + words[0].size());
    const size_t b = rest.find_first_not_of(" \t");
    rest = b == std::string::npos ? "" : rest.substr(b);
    while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t' || rest.back() == '\r')) rest.pop_back();
    if (rest.empty()) {
      *error = words[0] + " takes a widget's name";
      return false;
    }
    cmd.op = op == "ui_press" ? ScriptOp::kUiPress : ScriptOp::kUiWhere;
    cmd.text = rest;
    *out = cmd;
    return true;
  }
  if (op == "ui_set") {
    // A name, then the rest of the line as written (a path, an address; may be empty).
    if (words.size() < 2) {
      *error = "ui_set takes a field name and its text";
      return false;
    }
    cmd.op = ScriptOp::kUiSet;
    cmd.text = words[1];
    const size_t at = line.find(words[1], line.find(words[0]) + words[0].size()) + words[1].size();
    std::string rest = line.substr(at);
    const size_t b = rest.find_first_not_of(" \t");
    rest = b == std::string::npos ? "" : rest.substr(b);
    while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t' || rest.back() == '\r')) rest.pop_back();
    cmd.words = {rest};
    *out = cmd;
    return true;
  }
  const auto it = kOps.find(op);
  if (it == kOps.end()) {
    *error = "unknown command '" + words[0] + "'";
    return false;
  }
  const Shape& shape = it->second;
  cmd.op = shape.op;
  size_t i = 1;
  if (shape.chord || shape.text) {
    // One word, then (the wait commands) an optional timeout.
    if (words.size() < 2 || words.size() > 2 + shape.max_numbers) {
      *error = words[0] + (shape.max_numbers ? " takes one argument and an optional timeout" : " takes one argument");
      return false;
    }
    for (size_t w = 2; w < words.size(); ++w) {
      float v;
      if (!parse_float(words[w], &v)) {
        *error = "unexpected '" + words[w] + "'";
        return false;
      }
      cmd.numbers.push_back(v);
    }
    if (shape.chord && !parse_key_chord(words[1], &cmd.chord)) {
      *error = "unknown key '" + words[1] + "'";
      return false;
    }
    cmd.text = words[1];
    if (cmd.op == ScriptOp::kCoords && cmd.text != "frame" && cmd.text != "window") {
      *error = "coords takes frame or window";
      return false;
    }
    if (cmd.op == ScriptOp::kLayout && cmd.text != "single" && cmd.text != "dual" && cmd.text != "quad") {
      *error = "layout takes single, dual or quad";
      return false;
    }
    if (cmd.op == ScriptOp::kWaitLink && cmd.text != "connected" && cmd.text != "connecting" &&
        cmd.text != "disconnected") {
      *error = "wait_link takes connected, connecting or disconnected";
      return false;
    }
    if (cmd.op == ScriptOp::kWaitShader && cmd.text != "custom" && cmd.text != "generated") {
      *error = "wait_shader takes custom or generated";
      return false;
    }
    if (cmd.op == ScriptOp::kWaitScene) {
      // A revision is a uint64: read it exactly, not as a float.
      char* end = nullptr;
      errno = 0;
      cmd.revision = std::strtoull(cmd.text.c_str(), &end, 10);
      if (cmd.text[0] < '0' || cmd.text[0] > '9' || !end || *end != '\0' || errno == ERANGE) {
        *error = "wait_scene takes a scene revision (an unsigned integer)";
        return false;
      }
    }
    if (cmd.op == ScriptOp::kPage && cmd.text != "viewport" && cmd.text != "scene" &&
        cmd.text != "raymarching" && cmd.text != "lighting" && cmd.text != "analysis" &&
        cmd.text != "shader" && cmd.text != "meshes" && cmd.text != "materials") {
      *error = "page takes viewport, scene, raymarching, lighting, analysis, shader, meshes or materials";
      return false;
    }
    *out = cmd;
    return true;
  }
  for (; i < words.size(); ++i) {
    float v;
    if (!parse_float(words[i], &v)) break;
    cmd.numbers.push_back(v);
  }
  if (cmd.numbers.size() < shape.min_numbers || cmd.numbers.size() > shape.max_numbers) {
    *error = words[0] + " takes " + std::to_string(shape.min_numbers) +
             (shape.max_numbers != shape.min_numbers ? "-" + std::to_string(shape.max_numbers) : "") +
             " numbers";
    return false;
  }
  if (i < words.size()) {
    if (!shape.button || i + 1 != words.size() || !parse_button(words[i], &cmd.button)) {
      *error = "unexpected '" + words[i] + "'";
      return false;
    }
  }
  if (cmd.op == ScriptOp::kDrag && cmd.numbers[4] < 1) {
    *error = "drag needs at least one step";
    return false;
  }
  if (cmd.op == ScriptOp::kUiDrag && cmd.numbers.size() > 4 && cmd.numbers[4] < 1) {
    *error = "ui_drag needs at least one step";
    return false;
  }
  *out = cmd;
  return true;
}

}  // namespace dfm::gui
