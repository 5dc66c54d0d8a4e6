#include "file_dialog.h"

#include <imgui.h>

#include <cstdio>
#include <filesystem>

namespace dfm::gui {

void FileDialog::open(std::string purpose, Mode mode, std::string title, const std::string& path,
                      std::vector<std::string> extensions) {
  purpose_ = std::move(purpose);
  mode_ = mode;
  title_ = std::move(title);
  extensions_ = std::move(extensions);
  dir_ = starting_directory(path);
  std::string name;
  std::error_code ec;
  if (!path.empty() && !std::filesystem::is_directory(path, ec)) name = std::filesystem::path(path).filename().string();
  std::snprintf(name_, sizeof name_, "%s", name.c_str());
  chosen_.clear();
  pending_open_ = true;
  choose_ = false;
  refresh();
}

void FileDialog::refresh() {
  error_.clear();
  if (!list_directory(dir_, extensions_, &entries_, &error_)) entries_.clear();
}

bool FileDialog::enter(const std::string& name) {
  if (name == "..") {
    dir_ = parent_directory(dir_);
  } else {
    const std::string p = join_path(dir_, name);
    std::error_code ec;
    if (!std::filesystem::is_directory(p, ec)) return false;
    dir_ = p;
  }
  name_[0] = '\0';
  refresh();
  return true;
}

bool FileDialog::set_field(const std::string& name, const std::string& text) {
  if (!is_open()) return false;
  if (name == "file:name") {
    std::snprintf(name_, sizeof name_, "%s", text.c_str());
    return true;
  }
  if (name == "file:dir") {
    dir_ = starting_directory(text);
    refresh();
    return true;
  }
  return false;
}

bool FileDialog::draw(const NoteFn& note) {
  if (!is_open()) return false;
  const std::string id = title_ + "##file_dialog";
  if (pending_open_) {
    ImGui::OpenPopup(id.c_str());
    pending_open_ = false;
    open_ = true;
  }
  ImGui::SetNextWindowSize(ImVec2(560, 420), ImGuiCond_Appearing);
  bool chosen = false;
  bool keep = true;
  if (!ImGui::BeginPopupModal(id.c_str(), &keep)) {
    open_ = false;
    return false;
  }
  // The folder, and Up.
  if (ImGui::Button("Up")) enter("..");
  note("file:up");
  ImGui::SameLine();
  ImGui::TextUnformatted(dir_.c_str());
  if (!extensions_.empty()) {
    std::string list;
    for (const std::string& e : extensions_) list += (list.empty() ? "" : " ") + e;
    ImGui::TextDisabled("showing folders and %s files", list.c_str());
  }
  const float footer = ImGui::GetFrameHeightWithSpacing() * 2.0f + ImGui::GetTextLineHeightWithSpacing();
  ImGui::BeginChild("##entries", ImVec2(0, -footer), true);
  if (!error_.empty()) ImGui::TextColored(ImVec4(1, 0.45f, 0.45f, 1), "%s", error_.c_str());
  std::string enter_dir;
  for (const DirEntry& e : entries_) {
    const std::string label = e.directory ? e.name + "/" : e.name;
    const bool selected = !e.directory && e.name == name_;
    if (ImGui::Selectable(label.c_str(), selected, ImGuiSelectableFlags_AllowDoubleClick)) {
      if (e.directory) {
        enter_dir = e.name;  // after the loop: entering replaces entries_
      } else {
        std::snprintf(name_, sizeof name_, "%s", e.name.c_str());
        if (ImGui::IsMouseDoubleClicked(0)) choose_ = true;
      }
    }
    note("file:entry:" + e.name);
    if (!e.directory && ImGui::IsItemHovered()) ImGui::SetTooltip("%llu bytes", static_cast<unsigned long long>(e.size));
  }
  if (entries_.empty() && error_.empty()) ImGui::TextDisabled("(no folders or matching files here)");
  ImGui::EndChild();
  if (!enter_dir.empty()) enter(enter_dir);

  ImGui::SetNextItemWidth(-1.0f);
  const bool submitted = ImGui::InputText("##name", name_, sizeof name_, ImGuiInputTextFlags_EnterReturnsTrue);
  note("file:name");
  if (submitted) choose_ = true;
  const std::string path = name_[0] ? join_path(dir_, name_) : std::string();
  std::error_code ec;
  const bool exists = !path.empty() && std::filesystem::exists(path, ec);
  if (mode_ == Mode::kSave && exists) ImGui::TextDisabled("%s exists and will be replaced", name_);
  else if (mode_ == Mode::kOpen && !path.empty() && !exists) ImGui::TextDisabled("no file %s here", name_);
  else ImGui::TextUnformatted("");
  const bool can_choose = !path.empty() && (mode_ == Mode::kSave || exists);
  ImGui::BeginDisabled(!can_choose);
  if (ImGui::Button(mode_ == Mode::kSave ? "Save" : "Open", ImVec2(100, 0))) choose_ = true;
  note("file:ok");
  ImGui::EndDisabled();
  ImGui::SameLine();
  if (ImGui::Button("Cancel", ImVec2(100, 0))) keep = false;
  note("file:cancel");
  if (choose_) {
    choose_ = false;
    if (name_[0] && enter(name_)) {
      // A folder's name typed or double-clicked: walk into it.
    } else if (can_choose) {
      chosen_ = path;
      chosen = true;
      keep = false;
    }
  }
  if (!keep) {
    ImGui::CloseCurrentPopup();
    open_ = false;
  }
  ImGui::EndPopup();
  return chosen;
}

}  // namespace dfm::gui
