// What the GUI's file dialog lists (file_dialog.h), without ImGui: the folders and the
// files of one directory, and path arithmetic, on std::filesystem. Unit-tested in
// tests/gui/gui_core_test.cpp.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dfm::gui {

struct DirEntry {
  std::string name;        // without the folder
  bool directory = false;
  uint64_t size = 0;       // bytes, files only
};

// `name` ends with one of `extensions` (".obj", compared without regard to case); every
// name matches an empty list.
bool has_extension(const std::string& name, const std::vector<std::string>& extensions);

// The folders of `dir`, then its files that match `extensions`, each group sorted by name;
// hidden entries (a leading '.') are left out. False, with the reason, when `dir` cannot
// be read (*out is then empty).
bool list_directory(const std::string& dir, const std::vector<std::string>& extensions,
                    std::vector<DirEntry>* out, std::string* error);

// The folder a dialog opens in for `path`: the folder itself when `path` is one, else the
// folder of the file it names when that exists, else the working directory; absolute.
std::string starting_directory(const std::string& path);

// The folder above `dir` ("/" stays "/"), and `dir` joined with `name`.
std::string parent_directory(const std::string& dir);
std::string join_path(const std::string& dir, const std::string& name);

}  // namespace dfm::gui
