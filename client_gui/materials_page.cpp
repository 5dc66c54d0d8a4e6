// The Materials page (§5.2.3, §5.9): every material node under Lighting with a swatch (a
// thumbnail for images), adding colours, solid textures and images, editing and deleting
// them, and assigning them to objects: by buttons for the selection, or by dragging a row
// onto an object in the modeling view (the view is a drop target while a material is
// dragged; the drop picks the object under the cursor).
#include <GLFW/glfw3.h>  // GL 1.x: the thumbnail textures
#include <imgui.h>
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>

#include "panels.h"

namespace dfm::gui {
namespace {

constexpr const char* kMaterialPayload = "DFM_MATERIAL";
constexpr uint32_t kThumbnailSize = 64;  // GetImage max_size: the swatch is drawn at 24 px
constexpr float kRowHeight = 28.0f;
constexpr int kTypeImage = 1;
constexpr const char* kTypeNames[] = {"colour", "image", "checkerboard", "wood", "marble"};
const ImVec4 kErrorColour(0.95f, 0.45f, 0.40f, 1.0f);

int material_type(const SceneMirror& scene, uint32_t id) {
  const v1::Param* p = scene.param(id, "type");
  return p && p->value_size() ? int(std::lround(p->value(0))) : 0;
}

ImU32 param_colour(const SceneMirror& scene, uint32_t id, const char* name) {
  const v1::Param* p = scene.param(id, name);
  if (!p || p->value_size() < 3) return IM_COL32(128, 128, 128, 255);
  return ImGui::ColorConvertFloat4ToU32(ImVec4(p->value(0), p->value(1), p->value(2), 1.0f));
}

// A swatch of `size` pixels at `at`: the thumbnail when there is one, otherwise the
// colours in the texture's pattern (checks, rings, veins), so rows tell solid textures apart.
void draw_swatch(ImDrawList* dl, const SceneMirror& scene, uint32_t id, ImVec2 at, float size,
                 unsigned int texture) {
  const ImVec2 end(at.x + size, at.y + size);
  const ImU32 a = param_colour(scene, id, "color"), b = param_colour(scene, id, "color2");
  const int type = material_type(scene, id);
  if (texture) {
    dl->AddImage(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(texture)), at, end);
  } else if (type == 2) {
    const float c = size / 4.0f;
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i)
        dl->AddRectFilled(ImVec2(at.x + float(i) * c, at.y + float(j) * c),
                          ImVec2(at.x + float(i + 1) * c, at.y + float(j + 1) * c), (i + j) % 2 ? b : a);
  } else if (type == 3) {
    const float c = size / 6.0f;
    for (int i = 0; i < 6; ++i)
      dl->AddRectFilled(ImVec2(at.x + float(i) * c, at.y), ImVec2(at.x + float(i + 1) * c, end.y), i % 2 ? b : a);
  } else if (type == 4) {
    dl->AddRectFilled(at, end, a);
    dl->PushClipRect(at, end, true);
    for (float t = -size; t < size; t += size / 3.0f)
      dl->AddLine(ImVec2(at.x + t, end.y), ImVec2(at.x + t + size, at.y), b, 2.0f);
    dl->PopClipRect();
  } else {
    dl->AddRectFilled(at, end, a);
  }
  dl->AddRect(at, end, IM_COL32(0, 0, 0, 160));
}

// Buttons that wrap onto the next line when the panel is too narrow for them.
bool flow_button(const char* label, bool first) {
  const ImGuiStyle& style = ImGui::GetStyle();
  const float width = ImGui::CalcTextSize(label).x + 2.0f * style.FramePadding.x;
  if (!first) {
    ImGui::SameLine();
    if (ImGui::GetContentRegionAvail().x < width) ImGui::NewLine();
  }
  return ImGui::Button(label);
}

}  // namespace

std::vector<const v1::Node*> Panels::materials(bool images_only) const {
  std::vector<const v1::Node*> out;
  const v1::Node* lighting = scene_.find(kLightingId);
  if (!lighting) return out;
  for (uint32_t child : lighting->children()) {
    const v1::Node* n = scene_.find(child);
    if (!n || n->kind() != v1::NODE_KIND_MATERIAL) continue;
    if (images_only && material_type(scene_, child) != kTypeImage) continue;
    out.push_back(n);
  }
  return out;
}

unsigned int Panels::thumbnail(uint32_t asset) {
  MaterialsUi& m = materials_;
  if (m.thumbs_viewer != viewer_.viewer_id) {
    // A new session (or server): what failed before may work now.
    m.thumbs_viewer = viewer_.viewer_id;
    for (auto it = m.thumbs.begin(); it != m.thumbs.end();)
      it = it->second.state == MaterialsUi::Thumb::State::kFailed ? m.thumbs.erase(it) : std::next(it);
  }
  if (!asset || !viewer_.viewer_id) return 0;
  const auto found = m.thumbs.find(asset);
  if (found != m.thumbs.end())
    return found->second.state == MaterialsUi::Thumb::State::kReady ? found->second.texture : 0;
  m.thumbs[asset] = MaterialsUi::Thumb{};
  commands_.fetch_image(asset, kThumbnailSize, [this, asset](const grpc::Status& st, const v1::ImageData& img) {
    MaterialsUi::Thumb& t = materials_.thumbs[asset];
    t.state = MaterialsUi::Thumb::State::kFailed;  // the swatch stands in
    if (!st.ok()) return;
    int w = 0, h = 0, n = 0;
    stbi_uc* rgba = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(img.png().data()),
                                          int(img.png().size()), &w, &h, &n, 4);
    if (!rgba) return;
    if (!t.texture) glGenTextures(1, &t.texture);
    glBindTexture(GL_TEXTURE_2D, t.texture);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, rgba);
    stbi_image_free(rgba);
    t.state = MaterialsUi::Thumb::State::kReady;
  });
  return 0;
}

void Panels::draw_materials_page() {
  if (!scene_.has_snapshot() || catalogue_.empty()) {
    ImGui::TextDisabled("waiting for the scene");
    return;
  }
  MaterialsUi& m = materials_;
  if (!catalogue_.find(v1::NODE_KIND_MATERIAL)) {
    ImGui::TextWrapped("This server has no materials (its catalogue lacks the material kind).");
    return;
  }
  ImGui::TextWrapped("Colours, solid textures and images (§5.9). Drag a material onto an object "
                     "in the view to assign it.");
  struct AddButton {
    const char* label;
    int type;
  };
  const AddButton adds[] = {{"Add colour", 0}, {"Add checkerboard", 2}, {"Add wood", 3}, {"Add marble", 4}};
  for (size_t i = 0; i < std::size(adds); ++i) {
    if (flow_button(adds[i].label, i == 0)) {
      m.error.clear();
      commands_.add_material(adds[i].type, [this](const grpc::Status& st, const v1::AddNodeResponse& r) {
        if (st.ok()) materials_.selected = r.id();
        else materials_.error = "Add: " + (st.error_message().empty() ? describe_status(st) : st.error_message());
      });
    }
    note_item(adds[i].label);
  }
  if (ImGui::Button("Browse...##image")) {
    open_file_dialog("image", FileDialog::Mode::kOpen, "Choose an image", m.image_path, {".png", ".jpg", ".jpeg"});
  }
  note_item("materials:browse");
  ImGui::SameLine();
  const float load_width = ImGui::CalcTextSize("Load image...").x + 2.0f * ImGui::GetStyle().FramePadding.x;
  ImGui::SetNextItemWidth(std::max(60.0f, ImGui::GetContentRegionAvail().x - load_width -
                                              ImGui::GetStyle().ItemSpacing.x));
  ImGui::InputTextWithHint("##image_path", "PNG or JPEG file on this computer", m.image_path, sizeof m.image_path);
  ImGui::SameLine();
  ImGui::BeginDisabled(m.loading || !m.image_path[0]);
  if (ImGui::Button("Load image...")) {
    m.loading = true;
    m.error.clear();
    commands_.add_image(m.image_path, [this](const grpc::Status& st, const v1::AddNodeResponse& r) {
      materials_.loading = false;
      if (st.ok()) {
        materials_.selected = r.id();
        materials_.status = "loaded " + r.node().name();
      } else {
        // The server's reason in its words: not a PNG or JPEG, too large, damaged.
        materials_.error = "Load image: " + (st.error_message().empty() ? describe_status(st) : st.error_message());
      }
    });
  }
  ImGui::EndDisabled();
  if (!m.error.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, kErrorColour);
    ImGui::TextWrapped("%s", m.error.c_str());
    ImGui::PopStyleColor();
    ImGui::SameLine();
    if (ImGui::SmallButton("x##error")) m.error.clear();
  }

  const std::vector<const v1::Node*> list = materials(false);
  if (m.selected && !scene_.find(m.selected)) m.selected = 0;  // deleted (here or elsewhere)
  const float rows = float(std::clamp(int(list.size()), 3, 8));
  const float list_height = rows * (kRowHeight + ImGui::GetStyle().ItemSpacing.y) + 2.0f * ImGui::GetStyle().WindowPadding.y;
  ImGui::BeginChild("##materials", ImVec2(0, list_height), true);
  if (list.empty()) ImGui::TextDisabled("No materials yet: add a colour, a texture or an image.");
  for (const v1::Node* mat : list) draw_material_row(*mat);
  ImGui::EndChild();

  if (!m.status.empty()) ImGui::TextWrapped("%s", m.status.c_str());
  ImGui::Separator();
  if (const v1::Node* mat = m.selected ? scene_.find(m.selected) : nullptr) draw_material_editor(*mat);
  else ImGui::TextDisabled("Select a material to edit it.");
}

void Panels::draw_material_row(const v1::Node& mat) {
  MaterialsUi& m = materials_;
  const uint32_t id = mat.id();
  const int type = material_type(scene_, id);
  unsigned int texture = 0;
  if (type == kTypeImage) {
    const v1::Param* image = scene_.param(id, "image");
    if (image && image->value_size()) texture = thumbnail(uint32_t(std::lround(image->value(0))));
  }
  ImGui::PushID(int(id));
  const ImVec2 at = ImGui::GetCursorScreenPos();
  if (ImGui::Selectable("##row", m.selected == id, ImGuiSelectableFlags_None, ImVec2(0, kRowHeight)))
    m.selected = id;
  const ImVec2 row_max = ImGui::GetItemRectMax();
  note_item("material:" + mat.name());
  if (ImGui::IsItemHovered() && !ImGui::GetDragDropPayload())
    ImGui::SetTooltip("drag onto an object in the view to assign %s", mat.name().c_str());
  if (ImGui::BeginDragDropSource(ImGuiDragDropFlags_None)) {
    ImGui::SetDragDropPayload(kMaterialPayload, &id, sizeof id);
    const ImVec2 p = ImGui::GetCursorScreenPos();
    draw_swatch(ImGui::GetWindowDrawList(), scene_, id, p, 20.0f, texture);
    ImGui::Dummy(ImVec2(20.0f, 20.0f));
    ImGui::SameLine();
    ImGui::Text("assign %s", mat.name().c_str());
    ImGui::EndDragDropSource();
  }
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const float swatch = kRowHeight - 4.0f;
  draw_swatch(dl, scene_, id, ImVec2(at.x + 2.0f, at.y + 2.0f), swatch, texture);
  const float text_y = at.y + 0.5f * (kRowHeight - ImGui::GetTextLineHeight());
  dl->AddText(ImVec2(at.x + swatch + 10.0f, text_y), ImGui::GetColorU32(ImGuiCol_Text), mat.name().c_str());
  const char* type_name = type >= 0 && type < int(std::size(kTypeNames)) ? kTypeNames[type] : "?";
  char right[48];
  std::snprintf(right, sizeof right, "%s #%u", type_name, id);
  const float right_w = ImGui::CalcTextSize(right).x;
  dl->AddText(ImVec2(row_max.x - right_w - 4.0f, text_y), ImGui::GetColorU32(ImGuiCol_TextDisabled), right);
  ImGui::PopID();
}

void Panels::draw_material_editor(const v1::Node& mat) {
  MaterialsUi& m = materials_;
  const uint32_t id = mat.id();
  const int type = material_type(scene_, id);
  // How many objects use it (the server refuses to delete a material in use).
  int users = 0, displaced = 0;
  for (uint32_t object : commands_.primitives_below(kDistanceFieldId, "material")) {
    const v1::Param* p = scene_.param(object, "material");
    const v1::Param* d = scene_.param(object, "displacement");
    users += p && p->value_size() && uint32_t(std::lround(p->value(0))) == id;
    displaced += d && d->value_size() && uint32_t(std::lround(d->value(0))) == id;
  }
  ImGui::Text("%s", mat.name().c_str());
  ImGui::SameLine();
  ImGui::TextDisabled("(#%u, %d object%s%s)", id, users, users == 1 ? "" : "s",
                      displaced ? ", displacement map" : "");
  if (const v1::KindSpec* kind = catalogue_.find(mat.kind())) {
    Target t;
    t.node = id;
    t.node_name = mat.name();
    // Only what the type uses: the second colour, frequency and turbulence shape the solid
    // textures (turbulence: wood and marble); the image is fixed when it is loaded.
    for (const v1::ParamSpec& spec : kind->params()) {
      const std::string& name = spec.name();
      if (name == "image") continue;
      if ((name == "color2" || name == "frequency") && type < 2) continue;
      if (name == "turbulence" && type < 3) continue;
      param_widget(spec, scene_.param(id, name), t);
    }
  }
  if (type == kTypeImage) {
    const v1::Param* image = scene_.param(id, "image");
    const uint32_t asset = image && image->value_size() ? uint32_t(std::lround(image->value(0))) : 0;
    if (const unsigned int tex = thumbnail(asset)) {
      ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(tex)), ImVec2(64, 64));
      ImGui::SameLine();
    }
    ImGui::TextDisabled("image asset #%u", asset);
  }

  const uint32_t selected = viewer_.selected;
  const v1::Node* object = selected ? scene_.find(selected) : nullptr;
  ImGui::BeginDisabled(!object);
  if (ImGui::Button("Assign to selected")) {
    const int n = commands_.assign_material(selected, id);
    m.status = n ? "assigned " + mat.name() + " to " + std::to_string(n) + " object" + (n == 1 ? "" : "s")
                 : "the selection holds no object that takes a material";
  }
  ImGui::EndDisabled();
  if (!object && ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("select an object in the view or on the Scene page first");
  ImGui::BeginDisabled(!object || type != kTypeImage);
  if (ImGui::Button("Use as displacement of selected")) {
    const int n = commands_.assign_material(selected, id, "displacement");
    m.status = n ? mat.name() + " displaces " + std::to_string(n) + " object" + (n == 1 ? "" : "s")
                 : "the selection holds no object that takes a displacement map";
  }
  ImGui::EndDisabled();
  if (type != kTypeImage && ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("displacement maps are images (§5.9.3)");
  ImGui::BeginDisabled(type != kTypeImage);
  if (ImGui::Button("Use as environment")) {
    // Keeps an environment box a box; the gradient becomes a sphere.
    const v1::Param* mode = scene_.param(kLightingId, "background_mode");
    const float current = mode && mode->value_size() ? mode->value(0) : 0.0f;
    commands_.begin_group("Use " + mat.name() + " as environment");
    if (current == 0.0f) commands_.set_param(kLightingId, "background_mode", {1.0f}, false);
    commands_.set_param(kLightingId, "environment", {float(id)}, false);
    commands_.end_group();
    m.status = mat.name() + " is the environment";
  }
  ImGui::EndDisabled();
  if (type != kTypeImage && ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled))
    ImGui::SetTooltip("environments are images (§3.6.3)");
  ImGui::SameLine();
  const bool delete_pressed = ImGui::Button("Delete");
  note_item("material:delete");
  if (delete_pressed) {
    m.error.clear();
    const std::string name = mat.name();
    commands_.delete_node(id, [this, name](const grpc::Status& st) {
      if (st.ok()) {
        materials_.status = "deleted " + name;
      } else {
        // Refused, e.g. because objects still use it: the server says which.
        materials_.error = "Delete: " + (st.error_message().empty() ? describe_status(st) : st.error_message());
      }
    });
  }
}

void Panels::draw_view_drop_target(const Rect& view) {
  // Only while a material is dragged: otherwise a window over the view would take the
  // mouse from the modeling view (ImGui's WantCaptureMouse).
  const ImGuiPayload* payload = ImGui::GetDragDropPayload();
  if (!payload || !payload->IsDataType(kMaterialPayload)) return;
  ImGui::SetNextWindowPos(ImVec2(view.x, view.y));
  ImGui::SetNextWindowSize(ImVec2(view.w, view.h));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowPadding, ImVec2(0, 0));
  ImGui::PushStyleVar(ImGuiStyleVar_WindowBorderSize, 0.0f);
  ImGui::Begin("##view_drop", nullptr,
               ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings |
                   ImGuiWindowFlags_NoBackground | ImGuiWindowFlags_NoFocusOnAppearing |
                   ImGuiWindowFlags_NoBringToFrontOnFocus | ImGuiWindowFlags_NoNav);
  ImGui::PopStyleVar(2);
  ImGui::InvisibleButton("##view", ImVec2(view.w, view.h));
  if (ImGui::BeginDragDropTarget()) {
    uint32_t material = 0;
    std::memcpy(&material, payload->Data, std::min(sizeof material, size_t(payload->DataSize)));
    const v1::Node* mat = scene_.find(material);
    ImDrawList* dl = ImGui::GetWindowDrawList();
    const ImU32 colour = ImGui::GetColorU32(ImGuiCol_DragDropTarget);
    dl->AddRect(ImVec2(view.x + 2, view.y + 2), ImVec2(view.x + view.w - 2, view.y + view.h - 2), colour, 0.0f, 0, 2.0f);
    const std::string hint = "drop on an object to assign " + (mat ? mat->name() : "the material");
    const ImVec2 text = ImGui::CalcTextSize(hint.c_str());
    dl->AddRectFilled(ImVec2(view.x + 6, view.y + 6), ImVec2(view.x + 14 + text.x, view.y + 10 + text.y),
                      IM_COL32(0, 0, 0, 170), 3.0f);
    dl->AddText(ImVec2(view.x + 10, view.y + 8), colour, hint.c_str());
    if (const ImGuiPayload* dropped = ImGui::AcceptDragDropPayload(kMaterialPayload, ImGuiDragDropFlags_AcceptNoDrawDefaultRect)) {
      std::memcpy(&material, dropped->Data, std::min(sizeof material, size_t(dropped->DataSize)));
      const ImVec2 at = ImGui::GetIO().MousePos;
      drop_material(material, glm::vec2(at.x, at.y));
    }
    ImGui::EndDragDropTarget();
  }
  ImGui::End();
}

void Panels::drop_material(uint32_t material, glm::vec2 window_pos) {
  if (!mapping_.valid() || !mapping_.image.contains(window_pos)) {
    commands_.notify("drop the material on the image of the view", false);
    return;
  }
  // The object under the cursor, as a click in select mode would pick it (the outermost
  // group of §5.6), without changing the selection.
  commands_.pick(mapping_.to_frame(window_pos), [this, material](const grpc::Status& st, const v1::PickResponse& r) {
    if (!st.ok()) {
      commands_.notify("Pick: " + describe_status(st), true);
      return;
    }
    const v1::Node* mat = scene_.find(material);
    const std::string name = mat ? mat->name() : "material #" + std::to_string(material);
    if (!r.node_id()) {
      commands_.notify("no object under the cursor: " + name + " not assigned", false);
      materials_.status = "dropped on the background: nothing assigned";
      return;
    }
    const v1::Node* target = scene_.find(r.node_id());
    const int n = commands_.assign_material(r.node_id(), material);
    const std::string what = target ? target->name() : "#" + std::to_string(r.node_id());
    materials_.status = n ? "assigned " + name + " to " + what +
                                (n > 1 ? " (" + std::to_string(n) + " objects)" : std::string())
                          : what + " takes no material";
    commands_.notify(materials_.status, n == 0);
  });
}

}  // namespace dfm::gui
