#include "panels.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <utility>

#include "camera_math.h"

namespace dfm::gui {
namespace {

constexpr float kMinPanelWidth = 260.0f;
constexpr float kSplitterWidth = 6.0f;
constexpr ImGuiWindowFlags kFixedWindow =
    ImGuiWindowFlags_NoTitleBar | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoMove |
    ImGuiWindowFlags_NoCollapse | ImGuiWindowFlags_NoSavedSettings |
    ImGuiWindowFlags_NoBringToFrontOnFocus;

const char* const kModeNames[] = {"Camera", "Select", "Translate", "Rotate", "Scale"};
const char* const kModeKeys[] = {"C", "Q", "W", "E", "R"};
const char* const kCellNames[] = {"Main Viewport", "Top-Right", "Bottom-Left", "Bottom-Right"};

ImVec4 state_colour(LinkState s) {
  switch (s) {
    case LinkState::kConnected: return ImVec4(0.45f, 0.85f, 0.45f, 1.0f);
    case LinkState::kConnecting: return ImVec4(0.95f, 0.80f, 0.30f, 1.0f);
    case LinkState::kDisconnected: return ImVec4(0.95f, 0.40f, 0.35f, 1.0f);
  }
  return ImVec4(1, 1, 1, 1);
}

size_t component_count(const std::string& type) {
  if (type == "vec3" || type == "color") return 3;
  if (type == "quat") return 4;
  return 1;
}

// Integer parameters that are a choice among a few meanings (the catalogue's docs), shown
// as a combo. Only used when the catalogue's range has exactly this many values.
const std::vector<const char*>* choice_names(const std::string& param) {
  static const std::map<std::string, std::vector<const char*>> kChoices = {
      {"type", {"plain colour", "image texture", "3D checkerboard", "wood", "marble"}},
      {"mapping", {"auto (the kind's own)", "sphere", "box", "cylinder", "torus", "bounding box", "planar"}},
      {"shadow", {"none", "hard", "soft"}},
      {"background_mode", {"colour gradient", "environment sphere", "environment box"}},
  };
  const auto it = kChoices.find(param);
  return it == kChoices.end() ? nullptr : &it->second;
}

// The render settings that shape lights and shadows; the Lighting page shows them too.
constexpr const char* kLightingSettings[] = {"shadow_steps", "ao_samples", "ao_step", "ao_k1", "ao_k2"};

}  // namespace

Panels::Panels(Commands& commands, ViewerModel& viewer, SceneMirror& scene,
               CatalogueIndex& catalogue, std::string& save_path)
    : commands_(commands), viewer_(viewer), scene_(scene), catalogue_(catalogue),
      save_path_(save_path) {
  std::snprintf(save_path_buf_, sizeof save_path_buf_, "%s", save_path_.c_str());
}

Rect Panels::draw(const glm::vec2& window_size, const LinkStatus& link, const std::string& address,
                  const FrameStats& stats, v1::ViewerMode effective_mode) {
  edit_seen_ = false;
  ui_items_.clear();
  const float top = draw_toolbar(window_size.x);
  const float bottom = draw_status_bar(window_size, link, address, stats, effective_mode);
  panel_width_ = std::clamp(panel_width_, kMinPanelWidth, std::max(kMinPanelWidth, window_size.x * 0.6f));
  const Rect settings{window_size.x - panel_width_, top, panel_width_, std::max(1.0f, bottom - top)};
  draw_settings(settings);
  draw_slice_window();
  draw_topology_warning();
  draw_dialogs();
  frame_new_import();
  finish_stale_edit();
  const Rect view{0.0f, top, std::max(1.0f, settings.x - kSplitterWidth), std::max(1.0f, bottom - top)};
  draw_view_drop_target(view);
  return view;
}

float Panels::draw_toolbar(float width) {
  const ImGuiStyle& style = ImGui::GetStyle();
  const float height = ImGui::GetFrameHeight() + 2.0f * style.WindowPadding.y;
  ImGui::SetNextWindowPos(ImVec2(0, 0));
  ImGui::SetNextWindowSize(ImVec2(width, height));
  ImGui::Begin("##toolbar", nullptr, kFixedWindow | ImGuiWindowFlags_NoScrollbar);
  for (int m = 0; m < 5; ++m) {
    const bool current = viewer_.mode == v1::ViewerMode(m);
    if (current) ImGui::PushStyleColor(ImGuiCol_Button, ImGui::GetStyleColorVec4(ImGuiCol_ButtonActive));
    if (ImGui::Button(kModeNames[m])) commands_.set_mode(v1::ViewerMode(m));
    if (current) ImGui::PopStyleColor();
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s mode (%s)", kModeNames[m], kModeKeys[m]);
    ImGui::SameLine();
  }
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  const char* const layouts[] = {"Single", "Dual", "Quad"};
  for (int l = 0; l < 3; ++l) {
    if (ImGui::RadioButton(layouts[l], viewer_.layout == v1::Layout(l))) commands_.send_layout(v1::Layout(l));
    ImGui::SameLine();
  }
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  if (ImGui::Button("Undo")) commands_.undo();
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("Ctrl+Z%s%s", scene_.undo_label().empty() ? "" : ": ", scene_.undo_label().c_str());
  ImGui::SameLine();
  if (ImGui::Button("Redo")) commands_.redo();
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Ctrl+Shift+Z");
  ImGui::SameLine();
  if (ImGui::Button("Frame")) commands_.frame_selection();
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("F: frame the selection");
  ImGui::SameLine();
  if (ImGui::Button("Connect...")) connect_.open_request = true;
  note_item("Connect...");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("another server, a token, a TLS certificate");
  ImGui::SameLine();
  if (ImGui::Button("Open...")) {
    open_file_dialog("load", FileDialog::Mode::kOpen, "Open a scene", save_path_, {".json"});
  }
  note_item("Open...");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("load a scene file from this computer (replaces the scene; undo brings it back)");
  ImGui::SameLine();
  if (ImGui::Button("Save")) commands_.save_scene(save_path_);
  note_item("Save");
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("Ctrl+S: save the scene to this file");
  ImGui::SameLine();
  if (ImGui::Button("Save as...")) {
    open_file_dialog("save", FileDialog::Mode::kSave, "Save the scene", save_path_, {".json"});
  }
  note_item("Save as...");
  ImGui::SameLine();
  ImGui::SetNextItemWidth(std::max(80.0f, ImGui::GetContentRegionAvail().x));
  if (ImGui::InputText("##save_path", save_path_buf_, sizeof save_path_buf_)) save_path_ = save_path_buf_;
  ImGui::End();
  return height;
}

float Panels::draw_status_bar(const glm::vec2& window_size, const LinkStatus& link,
                              const std::string& address, const FrameStats& stats,
                              v1::ViewerMode effective_mode) {
  const ImGuiStyle& style = ImGui::GetStyle();
  const float height = ImGui::GetTextLineHeight() + 2.0f * style.WindowPadding.y;
  const float y = window_size.y - height;
  ImGui::SetNextWindowPos(ImVec2(0, y));
  ImGui::SetNextWindowSize(ImVec2(window_size.x, height));
  ImGui::Begin("##status", nullptr, kFixedWindow | ImGuiWindowFlags_NoScrollbar);
  // Frames per second at the very left, as in §5.2.1, while frames come; otherwise what
  // the GUI waits for (a compile, a render, a job) or that it is idle, never "0.0 fps".
  if (!stats.activity.empty()) ImGui::TextUnformatted(stats.activity.c_str());
  else ImGui::Text("%5.1f fps", stats.fps);
  note_item("status:activity");
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("%d x %d%s, render %.1f ms, %llu frames", stats.width, stats.height,
                      stats.reduced ? " (reduced while interacting)" : "", stats.render_ms,
                      static_cast<unsigned long long>(stats.frames));
  ImGui::SameLine();
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  ImGui::Text("%s", kModeNames[std::clamp(int(effective_mode), 0, 4)]);
  ImGui::SameLine();
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  ImGui::TextUnformatted(describe_selection(scene_, viewer_.selected).c_str());
  ImGui::SameLine();
  ImGui::TextDisabled("|");
  ImGui::SameLine();
  switch (link.state) {
    case LinkState::kConnected:
      ImGui::TextColored(state_colour(link.state), "connected to %s", address.c_str());
      ImGui::SameLine();
      if (link.latency_ms >= 0) ImGui::Text("%.1f ms", link.latency_ms);
      else ImGui::TextDisabled("-- ms");
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", link.server.c_str());
      break;
    case LinkState::kConnecting:
      if (link.reason.empty()) {
        ImGui::TextColored(state_colour(link.state), "connecting to %s", address.c_str());
      } else {
        // Reconnecting after a failure: still "no server" to the user.
        ImGui::TextColored(state_colour(LinkState::kDisconnected), "no server at %s, retrying now",
                           address.c_str());
        if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", link.reason.c_str());
      }
      break;
    case LinkState::kDisconnected:
      ImGui::TextColored(state_colour(link.state), "no server at %s, retry in %.1f s",
                         address.c_str(), link.retry_in_s);
      if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", link.reason.c_str());
      break;
  }
  const Notice& n = commands_.notice();
  if (!n.text.empty() &&
      std::chrono::steady_clock::now() - n.at < std::chrono::seconds(n.error ? 10 : 4)) {
    ImGui::SameLine();
    ImGui::TextDisabled("|");
    ImGui::SameLine();
    if (n.error) ImGui::TextColored(ImVec4(0.95f, 0.45f, 0.40f, 1.0f), "%s", n.text.c_str());
    else ImGui::TextUnformatted(n.text.c_str());
  }
  if (!stats.program_error.empty()) {
    ImGui::SameLine();
    ImGui::TextColored(ImVec4(0.95f, 0.45f, 0.40f, 1.0f), "shader error");
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", stats.program_error.c_str());
  }
  ImGui::End();
  return y;
}

void Panels::draw_settings(const Rect& area) {
  // The splitter on the panel's left edge makes the modeling view wider or narrower.
  ImGui::SetNextWindowPos(ImVec2(area.x - kSplitterWidth, area.y));
  ImGui::SetNextWindowSize(ImVec2(kSplitterWidth, area.h));
  // (ImGui's default minimum window size is 32 pixels: lift it, or the splitter covers the
  // panel's first column.)
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowMinSize, ImVec2(1, 1));
  ImGui::Begin("##splitter", nullptr, kFixedWindow | ImGuiWindowFlags_NoScrollbar);
  ImGui::InvisibleButton("##split", ImVec2(kSplitterWidth, area.h));
  if (ImGui::IsItemHovered() || ImGui::IsItemActive()) ImGui::SetMouseCursor(ImGuiMouseCursor_ResizeEW);
  if (ImGui::IsItemActive()) panel_width_ -= ImGui::GetIO().MouseDelta.x;
  ImGui::End();
  ImGui::PopStyleVar(2);

  ImGui::SetNextWindowPos(ImVec2(area.x, area.y));
  ImGui::SetNextWindowSize(ImVec2(area.w, area.h));
  ImGui::Begin("Settings", nullptr, kFixedWindow);
  // Widgets take 60 % of the width, the labels the rest.
  ImGui::PushItemWidth(ImGui::GetContentRegionAvail().x * 0.6f);
  // In tab order; the numbers are show_page's.
  struct Page {
    const char* label;
    int number;
    void (Panels::*draw)();
  };
  static const Page kPages[] = {
      {"Viewport & Camera", 0, &Panels::draw_viewport_page}, {"Scene", 1, &Panels::draw_scene_page},
      {"Ray Marching", 2, &Panels::draw_render_page},        {"Lighting", 3, &Panels::draw_lighting_page},
      {"Materials", 7, &Panels::draw_materials_page},        {"Distance Analysis", 4, &Panels::draw_analysis_page},
      {"Shader", 5, &Panels::draw_shader_page},              {"Meshes", 6, &Panels::draw_mesh_page},
  };
  // The page buttons wrap onto as many rows as the panel's width needs, so every label is
  // shown whole at any width (an ImGui tab bar shrinks them to "View...", "Ray...").
  if (page_request_ >= 0) current_page_ = page_request_;
  const ImGuiStyle& style = ImGui::GetStyle();
  const float avail = ImGui::GetContentRegionAvail().x;
  float row_x = 0.0f;
  pages_clipped_ = 0;
  for (const Page& page : kPages) {
    const float w = ImGui::CalcTextSize(page.label).x + 2.0f * style.FramePadding.x;
    if (row_x > 0.0f && row_x + style.ItemSpacing.x + w <= avail) {
      ImGui::SameLine();
      row_x += style.ItemSpacing.x + w;
    } else {
      row_x = w;
    }
    const bool current = page.number == current_page_;
    ImGui::PushStyleColor(ImGuiCol_Button, ImGui::GetStyleColorVec4(current ? ImGuiCol_ButtonActive : ImGuiCol_Tab));
    ImGui::PushStyleColor(ImGuiCol_ButtonHovered, ImGui::GetStyleColorVec4(ImGuiCol_TabHovered));
    if (ImGui::Button(page.label, ImVec2(w, 0.0f))) current_page_ = page.number;
    ImGui::PopStyleColor(2);
    note_item(std::string("page:") + page.label);
    // What a user sees cut: a button narrower than its label, or one past the panel's edge.
    if (ImGui::GetItemRectSize().x + 0.5f < w ||
        ImGui::GetItemRectMax().x > ImGui::GetWindowPos().x + ImGui::GetWindowWidth() + 0.5f)
      ++pages_clipped_;
  }
  ImGui::Separator();
  page_shown_ = -1;
  // The page scrolls below the buttons, which stay in view.
  ImGui::BeginChild("##page", ImVec2(0.0f, 0.0f), false);
  ImGui::PushItemWidth(ImGui::GetContentRegionAvail().x * 0.6f);
  for (const Page& page : kPages) {
    if (page.number != current_page_) continue;
    page_shown_ = page.number;
    (this->*page.draw)();
  }
  ImGui::PopItemWidth();
  ImGui::EndChild();
  page_request_ = -1;
  ImGui::PopItemWidth();
  ImGui::End();
}

void Panels::draw_viewport_page() {
  if (viewer_.cameras.empty()) {
    ImGui::TextDisabled("not connected");
    return;
  }
  const int cells = layout_cell_count(viewer_.layout);
  viewer_.active_cell = std::clamp(viewer_.active_cell, 0, cells - 1);
  if (ImGui::BeginCombo("Viewport", kCellNames[viewer_.active_cell])) {
    for (int c = 0; c < cells; ++c)
      if (ImGui::Selectable(kCellNames[c], c == viewer_.active_cell)) viewer_.active_cell = c;
    ImGui::EndCombo();
  }
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("a click in a viewport makes it the active one");
  int& assigned = viewer_.cell_camera[size_t(viewer_.active_cell)];
  assigned = std::clamp(assigned, 0, int(viewer_.cameras.size()) - 1);
  if (ImGui::BeginCombo("Camera", viewer_.cameras[size_t(assigned)].name().c_str())) {
    for (int i = 0; i < int(viewer_.cameras.size()); ++i) {
      ImGui::PushID(i);
      if (ImGui::Selectable(viewer_.cameras[size_t(i)].name().c_str(), i == assigned)) {
        assigned = i;
        commands_.send_cameras(false);
      }
      ImGui::PopID();
    }
    ImGui::EndCombo();
  }
  if (ImGui::Button("Add camera")) {
    viewer_.cell_camera[size_t(viewer_.active_cell)] = viewer_.add_camera();
    commands_.send_cameras(false);
  }
  ImGui::SameLine();
  ImGui::BeginDisabled(assigned < 4);
  if (ImGui::Button("Remove camera") && viewer_.remove_camera(assigned)) commands_.send_cameras(false);
  ImGui::EndDisabled();
  if (assigned < 4 && ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("the four default cameras stay");

  v1::Camera& cam = viewer_.cameras[size_t(assigned)];
  const bool fixed = is_fixed_direction(cam);
  bool changed = false, active = false, released = false;
  auto track = [&] {
    active |= ImGui::IsItemActive();
    released |= ImGui::IsItemDeactivatedAfterEdit();
  };
  ImGui::Separator();
  ImGui::Text("%s camera%s", fixed ? "Orthographic" : "Perspective", fixed ? " (fixed direction)" : "");
  if (!fixed) {
    float fov = effective_fov_y(cam);
    if (ImGui::SliderFloat("Field of view", &fov, 5.0f, 150.0f, "%.1f deg")) {
      cam.set_fov_y(fov);
      changed = true;
    }
    track();
  } else {
    float h = effective_ortho_height(cam);
    if (ImGui::DragFloat("View height", &h, 0.05f, 0.01f, 1000.0f, "%.2f")) {
      cam.set_ortho_height(std::max(0.01f, h));
      changed = true;
    }
    track();
  }
  glm::vec3 target = to_glm(cam.target());
  if (ImGui::DragFloat3("Centre of interest", &target.x, 0.02f)) {
    // A fixed camera keeps its direction: the eye follows the target.
    if (fixed) set_vec3(cam.mutable_eye(), to_glm(cam.eye()) + (target - to_glm(cam.target())));
    set_vec3(cam.mutable_target(), target);
    changed = true;
  }
  track();
  if (!fixed) {
    glm::vec3 eye = to_glm(cam.eye());
    if (ImGui::DragFloat3("Eye", &eye.x, 0.02f)) {
      set_vec3(cam.mutable_eye(), eye);
      changed = true;
    }
    track();
  }
  if (changed) commands_.send_cameras(active);
  if (released || (camera_edit_ && !active)) {
    if (!changed) commands_.send_cameras(false);
  }
  camera_edit_ = active;

  if (viewer_.layout != v1::LAYOUT_SINGLE) {
    // Viewport sizes of the dual and quad layouts (the server divides the frame there).
    bool split_changed = ImGui::SliderFloat("Split width", &viewer_.split_x, 0.1f, 0.9f, "%.2f");
    if (viewer_.layout == v1::LAYOUT_QUAD) {
      split_changed |= ImGui::SliderFloat("Split height", &viewer_.split_y, 0.1f, 0.9f, "%.2f");
    }
    if (split_changed) commands_.send_split();
  }
  ImGui::Separator();
  bool hide_grid = viewer_.overlays.hide_grid(), hide_axes = viewer_.overlays.hide_axes(),
       hide_manip = viewer_.overlays.hide_manipulators();
  if (ImGui::Checkbox("Hide Grid", &hide_grid)) {
    viewer_.overlays.set_hide_grid(hide_grid);
    commands_.send_overlays();
  }
  if (ImGui::Checkbox("Hide orientation axes", &hide_axes)) {
    viewer_.overlays.set_hide_axes(hide_axes);
    commands_.send_overlays();
  }
  if (ImGui::Checkbox("Hide manipulators", &hide_manip)) {
    viewer_.overlays.set_hide_manipulators(hide_manip);
    commands_.send_overlays();
  }
  ImGui::TextDisabled("Overlays apply to every viewport of this viewer.");
  // §5.3.2: the view mode belongs to the viewport (two cells can show one camera shaded
  // and as a work image); anti-aliasing to the whole viewer.
  v1::ViewMode& view_mode = viewer_.cell_view_mode[size_t(viewer_.active_cell)];
  bool work_image = view_mode == v1::VIEW_WORK_IMAGE;
  if (ImGui::Checkbox("Thermographic (work image)", &work_image)) {
    view_mode = work_image ? v1::VIEW_WORK_IMAGE : v1::VIEW_SHADED;
    commands_.send_view_modes();
  }
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("sphere-tracing steps per pixel: black, blue, cyan, green, yellow, red\n"
                      "for 0 up to the Render page's max steps (linear)");
  static const char* const kViewModes[] = {"Shaded", "Work image", "Shadows & AO"};
  int mode_index = std::clamp(int(view_mode), 0, 2);
  if (ImGui::Combo("View mode", &mode_index, kViewModes, 3)) {
    view_mode = v1::ViewMode(mode_index);
    commands_.send_view_modes();
  }
  bool antialias = viewer_.quality.supersample() >= 2;
  if (ImGui::Checkbox("Anti-aliasing (2x2 supersampling)", &antialias)) {
    viewer_.quality.set_supersample(antialias ? 2 : 1);
    commands_.send_quality();
  }
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("every viewport of this viewer; about four times the frame cost\n"
                      "(frames while dragging stay plain)");
}

void Panels::draw_render_page() {
  const v1::Catalogue& cat = catalogue_.catalogue();
  if (cat.render_settings().empty()) {
    ImGui::TextDisabled("not connected");
    return;
  }
  ImGui::TextWrapped("Sphere tracing (§4.2-4.3): uniforms of the shader, no recompilation.");
  for (const v1::ParamSpec& spec : cat.render_settings()) render_setting_widget(spec);
}

void Panels::render_setting_widget(const v1::ParamSpec& spec) {
  const v1::Param* current = nullptr;
  for (const v1::Param& p : scene_.render_settings())
    if (p.name() == spec.name()) current = &p;
  Target t;
  t.render_setting = true;
  param_widget(spec, current, t);
}

void Panels::draw_lighting_page() {
  const v1::Node* lighting = scene_.find(kLightingId);
  if (!lighting) {
    ImGui::TextDisabled("not connected");
    return;
  }
  auto node_params = [&](const v1::Node& node) {
    const v1::KindSpec* kind = catalogue_.find(node.kind());
    if (!kind) return;
    Target t;
    t.node = node.id();
    t.node_name = node.name();
    for (const v1::ParamSpec& spec : kind->params()) param_widget(spec, scene_.param(node.id(), spec.name()), t);
  };
  // The Lighting node: ambient, specular exponent, background colour, background mode and
  // the environment image (a combo of the image materials, see choice_widget).
  ImGui::PushID(int(lighting->id()));
  node_params(*lighting);
  ImGui::PopID();

  // Shadows and ambient occlusion are render settings (SetRenderSettings), the same values
  // as on the Ray Marching page.
  ImGui::Separator();
  ImGui::TextDisabled("Shadows and ambient occlusion (eq. 4.3)");
  for (const char* name : kLightingSettings) {
    for (const v1::ParamSpec& spec : catalogue_.catalogue().render_settings())
      if (spec.name() == name) render_setting_widget(spec);
  }

  // The lights; materials live under Lighting too, but have a page of their own.
  ImGui::Separator();
  int lights = 0;
  for (uint32_t child : lighting->children()) {
    const v1::Node* light = scene_.find(child);
    if (!light) continue;
    const v1::KindSpec* kind = catalogue_.find(light->kind());
    if (!kind || kind->category() != v1::NODE_CATEGORY_LIGHT) continue;
    ++lights;
    ImGui::PushID(int(child));
    if (ImGui::CollapsingHeader(light->name().c_str(), ImGuiTreeNodeFlags_DefaultOpen)) {
      node_params(*light);
      if (ImGui::SmallButton("Delete light")) commands_.delete_node(child);
    }
    ImGui::PopID();
  }
  if (lights == 0) ImGui::TextDisabled("No lights: only the ambient term lights the scene.");
  for (const v1::KindSpec& k : catalogue_.catalogue().kinds()) {
    if (k.category() != v1::NODE_CATEGORY_LIGHT) continue;
    if (ImGui::Button(("Add " + k.display_name()).c_str())) commands_.add_node(k);
  }
}

bool Panels::choice_widget(const v1::ParamSpec& spec, const char* label, std::vector<float>* value,
                           bool* changed) {
  if (spec.type() != "int" || value->empty()) return false;
  const int current = int(std::lround((*value)[0]));
  std::vector<std::pair<int, std::string>> choices;
  const std::string& name = spec.name();
  if (name == "material" || name == "displacement" || name == "environment") {
    // References to material nodes (§5.9): displacement maps and environments are images.
    const bool images = name != "material";
    choices.emplace_back(0, name == "material" ? "none (own colour)" : "none");
    for (const v1::Node* m : materials(images))
      choices.emplace_back(int(m->id()), m->name() + " (#" + std::to_string(m->id()) + ")");
  } else if (const std::vector<const char*>* names = choice_names(name)) {
    if (spec.min() != 0.0f || int(std::lround(spec.max())) + 1 != int(names->size())) return false;
    for (size_t i = 0; i < names->size(); ++i) choices.emplace_back(int(i), (*names)[i]);
  } else {
    return false;
  }
  std::string preview = "#" + std::to_string(current) + " (missing)";
  for (const auto& c : choices)
    if (c.first == current) preview = c.second;
  const bool open = ImGui::BeginCombo(label, preview.c_str());
  if (!open && ImGui::IsItemHovered()) param_tooltip(spec);
  note_item("param:" + spec.name());
  if (open) {
    for (const auto& c : choices) {
      ImGui::PushID(c.first);
      if (ImGui::Selectable(c.second.c_str(), c.first == current) && c.first != current) {
        (*value)[0] = float(c.first);
        *changed = true;
      }
      if (c.first == current) ImGui::SetItemDefaultFocus();
      ImGui::PopID();
    }
    if (choices.size() == 1 && name != "material") ImGui::TextDisabled("(load an image on the Materials page)");
    ImGui::EndCombo();
  }
  return true;
}

void Panels::param_widget(const v1::ParamSpec& spec, const v1::Param* current, const Target& target) {
  const std::string key =
      (target.render_setting ? std::string("render") : std::to_string(target.node)) + ":" + spec.name();
  const size_t n = component_count(spec.type());
  std::vector<float> value;
  if (key == edit_key_) {
    value = edit_value_;
    edit_seen_ = true;
  } else if (current) {
    value.assign(current->value().begin(), current->value().end());
  } else {
    value.assign(spec.default_value().begin(), spec.default_value().end());
  }
  value.resize(n, 0.0f);
  const float lo = spec.min(), hi = spec.max();
  // The catalogue's display name ("Outer radius"); the identifier and the doc in the
  // tooltip. (An older server sends no display name: the identifier then.)
  const std::string& display = spec.display_name().empty() ? spec.name() : spec.display_name();
  const char* label = display.c_str();
  bool changed = false;
  ImGui::PushID(key.c_str());
  if (spec.type() == "bool") {
    bool b = value[0] != 0.0f;
    if (ImGui::Checkbox(label, &b)) {
      value[0] = b ? 1.0f : 0.0f;
      changed = true;
    }
  } else if (spec.type() == "int" && choice_widget(spec, label, &value, &changed)) {
    // A pick from a combo is one edit and one undo step: no group, no drag state.
    ImGui::PopID();
    if (!changed) return;
    if (target.render_setting) commands_.set_render_setting(spec.name(), value, false);
    else commands_.set_param(target.node, spec.name(), value, false);
    return;
  } else if (spec.type() == "int") {
    int i = int(std::lround(value[0]));
    if (hi - lo <= 4096.0f ? ImGui::SliderInt(label, &i, int(lo), int(hi))
                           : ImGui::DragInt(label, &i, 1.0f, int(lo), int(hi))) {
      value[0] = float(i);
      changed = true;
    }
  } else if (spec.type() == "float") {
    // A slider for a short range, a drag (speed relative to the value) for a long one.
    if (hi - lo <= 100.0f && hi > lo) {
      changed = ImGui::SliderFloat(label, &value[0], lo, hi, "%.4g",
                                   hi / std::max(lo, 1e-6f) > 1000.0f ? ImGuiSliderFlags_Logarithmic : 0);
    } else {
      const float speed = std::max(0.001f, std::fabs(value[0]) * 0.01f);
      changed = ImGui::DragFloat(label, &value[0], speed, lo, hi, "%.4g");
    }
  } else if (spec.type() == "color") {
    changed = ImGui::ColorEdit3(label, value.data(), ImGuiColorEditFlags_Float);
  } else if (spec.type() == "vec3") {
    changed = ImGui::DragFloat3(label, value.data(), 0.01f, lo, hi, "%.3f");
  } else if (spec.type() == "quat") {
    // Rotations are edited as Euler angles and sent as the quaternion the server keeps.
    glm::vec3 euler = key == edit_key_ ? edit_euler_ : quat_to_euler_degrees(value);
    if (ImGui::DragFloat3((display + " (deg)").c_str(), &euler.x, 0.5f, -360.0f, 360.0f, "%.1f")) {
      value = euler_degrees_to_quat(euler);
      changed = true;
    }
    if (key == edit_key_ || ImGui::IsItemActivated()) edit_euler_ = euler;
  } else {
    ImGui::TextDisabled("%s: unknown type %s", label, spec.type().c_str());
  }
  const bool activated = ImGui::IsItemActivated();
  const bool active = ImGui::IsItemActive();
  const bool deactivated = ImGui::IsItemDeactivated();
  if (ImGui::IsItemHovered()) param_tooltip(spec);
  note_item("param:" + spec.name());
  ImGui::PopID();

  if (activated) {
    // One drag is one undo step: everything until release goes into one group.
    edit_key_ = key;
    edit_seen_ = true;
    if (group_open_) commands_.end_group();
    commands_.begin_group("Edit " + (target.render_setting ? std::string("render settings") : target.node_name) +
                          " " + spec.name());
    group_open_ = true;
  }
  if (changed) {
    if (key == edit_key_) edit_value_ = value;
    if (target.render_setting) commands_.set_render_setting(spec.name(), value, active);
    else commands_.set_param(target.node, spec.name(), value, active);
  }
  if (deactivated && key == edit_key_) {
    edit_key_.clear();
    if (group_open_) commands_.end_group();
    group_open_ = false;
  }
}

void Panels::param_tooltip(const v1::ParamSpec& spec) {
  if (spec.doc().empty()) ImGui::SetTooltip("%s", spec.name().c_str());
  else ImGui::SetTooltip("%s: %s", spec.name().c_str(), spec.doc().c_str());
}

void Panels::note_item(const std::string& name) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  // Only what is on screen: a row scrolled out of the page cannot be clicked.
  if (!ImGui::IsItemVisible()) return;
  ui_items_[name] = Rect{a.x, a.y, b.x - a.x, b.y - a.y};
}

void Panels::finish_stale_edit() {
  // The edited widget vanished mid-drag (another page, the node deleted): close the group
  // so the history is not left open.
  if (!edit_key_.empty() && !edit_seen_) {
    edit_key_.clear();
    if (group_open_) commands_.end_group();
    group_open_ = false;
  }
}

}  // namespace dfm::gui
