// The Scene page (§5.2.2, §5.4.3): the scene graph as a tree with drag-and-drop
// re-parenting and reordering, the property editor of the selected node, the add menu.
#include <imgui.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

#include "panels.h"

namespace dfm::gui {
namespace {

constexpr const char* kNodePayload = "DFM_NODE";

const char* category_title(v1::NodeCategory c) {
  switch (c) {
    case v1::NODE_CATEGORY_PRIMITIVE: return "Primitives";
    case v1::NODE_CATEGORY_TRANSFORM: return "Transforms";
    case v1::NODE_CATEGORY_OPERATOR: return "Operators";
    case v1::NODE_CATEGORY_LIGHT: return "Lights";
    default: return nullptr;
  }
}

// Where a drop on a tree row puts the dragged node.
enum class DropZone { kBefore, kInto, kAfter };

}  // namespace

void Panels::draw_scene_page() {
  if (!scene_.has_snapshot()) {
    ImGui::TextDisabled("waiting for the scene");
    return;
  }
  if (ImGui::Button("Add...")) ImGui::OpenPopup("##add");
  draw_add_menu();
  ImGui::SameLine();
  ImGui::BeginDisabled(viewer_.selected == 0);
  if (ImGui::Button("Delete")) commands_.delete_selected();
  ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::TextDisabled("(?)");
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip(
        "Drag a node onto another to move it inside;\n"
        "onto the upper or lower edge of a row to put it before or after.\n"
        "The server refuses moves that break the scene's rules and says why.");

  const std::string& refused = commands_.move_error();
  if (!refused.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(0.95f, 0.45f, 0.40f, 1.0f));
    ImGui::TextWrapped("Move refused: %s", refused.c_str());
    ImGui::PopStyleColor();
    ImGui::SameLine();
    if (ImGui::SmallButton("x")) commands_.clear_move_error();
  }
  if (!scene_.compile_error().empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(0.95f, 0.45f, 0.40f, 1.0f));
    ImGui::TextWrapped("Shader did not compile; showing the last scene that did.");
    ImGui::PopStyleColor();
    if (ImGui::IsItemHovered()) ImGui::SetTooltip("%s", scene_.compile_error().c_str());
  }

  const float tree_height = std::max(120.0f, ImGui::GetContentRegionAvail().y * 0.5f);
  ImGui::BeginChild("##tree", ImVec2(0, tree_height), true);
  draw_tree(kRootId, 0);
  ImGui::EndChild();

  ImGui::Separator();
  if (viewer_.selected && scene_.find(viewer_.selected)) draw_properties(viewer_.selected);
  else ImGui::TextDisabled("Select a node to edit its properties.");
}

void Panels::draw_add_menu() {
  if (!ImGui::BeginPopup("##add")) return;
  const v1::NodeCategory order[] = {v1::NODE_CATEGORY_PRIMITIVE, v1::NODE_CATEGORY_TRANSFORM,
                                    v1::NODE_CATEGORY_OPERATOR, v1::NODE_CATEGORY_LIGHT};
  for (v1::NodeCategory c : order) {
    if (!ImGui::BeginMenu(category_title(c))) continue;
    for (const v1::KindSpec& k : catalogue_.catalogue().kinds()) {
      if (k.category() != c) continue;
      if (ImGui::MenuItem(k.display_name().c_str())) commands_.add_node(k);
      if (ImGui::IsItemHovered() && (c == v1::NODE_CATEGORY_TRANSFORM || c == v1::NODE_CATEGORY_OPERATOR))
        ImGui::SetTooltip("wraps the selected object when there is one");
    }
    ImGui::EndMenu();
  }
  ImGui::EndPopup();
}

void Panels::draw_tree(uint32_t id, int depth) {
  const v1::Node* node = scene_.find(id);
  if (!node || depth > 256) return;
  ImGuiTreeNodeFlags flags = ImGuiTreeNodeFlags_OpenOnArrow | ImGuiTreeNodeFlags_OpenOnDoubleClick |
                             ImGuiTreeNodeFlags_SpanAvailWidth | ImGuiTreeNodeFlags_DefaultOpen;
  if (node->children_size() == 0) flags |= ImGuiTreeNodeFlags_Leaf;
  if (viewer_.selected == id) flags |= ImGuiTreeNodeFlags_Selected;
  ImGui::PushID(int(id));
  const bool open = ImGui::TreeNodeEx("##node", flags, "%s", node->name().c_str());
  if (ImGui::IsItemClicked() && !ImGui::IsItemToggledOpen()) commands_.select(id);
  const ImVec2 row_min = ImGui::GetItemRectMin(), row_max = ImGui::GetItemRectMax();

  if (id != kRootId && id != kDistanceFieldId && id != kLightingId &&
      ImGui::BeginDragDropSource(ImGuiDragDropFlags_None)) {
    ImGui::SetDragDropPayload(kNodePayload, &id, sizeof id);
    ImGui::Text("move %s", node->name().c_str());
    ImGui::EndDragDropSource();
  }
  if (ImGui::BeginDragDropTarget()) {
    const float rel = (ImGui::GetIO().MousePos.y - row_min.y) / std::max(1.0f, row_max.y - row_min.y);
    const bool container = catalogue_.can_have_children(node->kind());
    DropZone zone = DropZone::kInto;
    if (id != kRootId) {
      if (container) zone = rel < 0.25f ? DropZone::kBefore : rel > 0.75f ? DropZone::kAfter : DropZone::kInto;
      else zone = rel < 0.5f ? DropZone::kBefore : DropZone::kAfter;
    }
    if (zone != DropZone::kInto) {
      const float y = zone == DropZone::kBefore ? row_min.y : row_max.y;
      ImGui::GetWindowDrawList()->AddLine(ImVec2(row_min.x, y), ImVec2(row_max.x, y),
                                          ImGui::GetColorU32(ImGuiCol_DragDropTarget), 2.0f);
    }
    const ImGuiDragDropFlags accept_flags =
        zone == DropZone::kInto ? 0 : ImGuiDragDropFlags_AcceptNoDrawDefaultRect;
    if (const ImGuiPayload* payload = ImGui::AcceptDragDropPayload(kNodePayload, accept_flags)) {
      uint32_t moved = 0;
      std::memcpy(&moved, payload->Data, sizeof moved);
      if (zone == DropZone::kInto) {
        commands_.move_node(moved, id, -1);
      } else if (const v1::Node* parent = scene_.find(node->parent())) {
        // MoveNode's index is the position after the move: count the siblings without
        // the moved node.
        std::vector<uint32_t> siblings;
        for (uint32_t c : parent->children())
          if (c != moved) siblings.push_back(c);
        const auto at = std::find(siblings.begin(), siblings.end(), id);
        int index = int(at - siblings.begin());
        if (zone == DropZone::kAfter) ++index;
        commands_.move_node(moved, parent->id(), index);
      }
    }
    ImGui::EndDragDropTarget();
  }
  ImGui::SameLine();
  ImGui::TextDisabled("%s", node->kind_name().c_str());
  if (open) {
    for (uint32_t child : node->children()) draw_tree(child, depth + 1);
    ImGui::TreePop();
  }
  ImGui::PopID();
}

void Panels::draw_properties(uint32_t id) {
  const v1::Node* node = scene_.find(id);
  if (!node) return;
  const v1::KindSpec* kind = catalogue_.find(node->kind());
  if (rename_for_ != id) {
    std::snprintf(rename_buf_, sizeof rename_buf_, "%s", node->name().c_str());
    rename_for_ = id;
  }
  const bool fixed_name = id == kRootId || id == kDistanceFieldId || id == kLightingId;
  ImGui::BeginDisabled(fixed_name);
  ImGui::InputText("Name", rename_buf_, sizeof rename_buf_);
  if (ImGui::IsItemDeactivatedAfterEdit() && node->name() != rename_buf_ && rename_buf_[0])
    commands_.rename_node(id, rename_buf_);
  if (!ImGui::IsItemActive() && node->name() != rename_buf_ && !ImGui::IsItemDeactivated())
    std::snprintf(rename_buf_, sizeof rename_buf_, "%s", node->name().c_str());
  ImGui::EndDisabled();
  if (kind) {
    ImGui::TextDisabled("%s (#%u)%s%s", kind->display_name().c_str(), id,
                        kind->equation().empty() ? "" : ", ", kind->equation().c_str());
    Target t;
    t.node = id;
    t.node_name = node->name();
    for (const v1::ParamSpec& spec : kind->params()) param_widget(spec, scene_.param(id, spec.name()), t);
    if (kind->params_size() == 0) ImGui::TextDisabled("no parameters");
  }
}

}  // namespace dfm::gui
