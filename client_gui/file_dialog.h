// A small file dialog for dfm-gui (Dear ImGui has none): a modal window that lists one
// folder (file_list.h: folders first, then the files of the extensions asked for), walks
// into folders and up, and takes a file name for saving. The chosen path is on this
// computer, the client's disk: loads, saves, imports and exports all read and write here.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "file_list.h"

namespace dfm::gui {

class FileDialog {
 public:
  enum class Mode { kOpen, kSave };
  // Records a drawn widget's rectangle under a name (Panels::note_item, for scripts).
  using NoteFn = std::function<void(const std::string&)>;

  // Opens on the next draw, in the folder of `path` (starting_directory) with `path`'s
  // file name in the name field. `purpose` tells the caller which request this answers
  // ("load", "save", "import", ...). `extensions`: ".obj" etc.; empty lists every file.
  void open(std::string purpose, Mode mode, std::string title, const std::string& path,
            std::vector<std::string> extensions);
  // Draws the dialog while it is open; true on the one frame a file was chosen (path()).
  bool draw(const NoteFn& note);
  bool is_open() const { return open_ || pending_open_; }
  const std::string& purpose() const { return purpose_; }
  Mode mode() const { return mode_; }
  // The chosen file: the folder joined with the name field.
  const std::string& path() const { return chosen_; }
  // Scripts (ui_set): "file:name" is the name field, "file:dir" the folder shown.
  bool set_field(const std::string& name, const std::string& text);
  const std::string& directory() const { return dir_; }

 private:
  void refresh();
  // The name field names a folder (or ".."): walk there instead of choosing.
  bool enter(const std::string& name);

  std::string purpose_, title_;
  Mode mode_ = Mode::kOpen;
  std::vector<std::string> extensions_;
  std::string dir_;
  std::vector<DirEntry> entries_;
  std::string error_;
  char name_[512] = {};
  std::string chosen_;
  bool pending_open_ = false, open_ = false;
  bool choose_ = false;  // a double click or a field setting asked to choose
};

}  // namespace dfm::gui
