#include "file_list.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

namespace dfm::gui {

namespace fs = std::filesystem;

bool has_extension(const std::string& name, const std::vector<std::string>& extensions) {
  if (extensions.empty()) return true;
  auto lower = [](std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return s;
  };
  const std::string n = lower(name);
  for (const std::string& e : extensions) {
    const std::string x = lower(e);
    if (n.size() > x.size() && n.compare(n.size() - x.size(), x.size(), x) == 0) return true;
  }
  return false;
}

bool list_directory(const std::string& dir, const std::vector<std::string>& extensions,
                    std::vector<DirEntry>* out, std::string* error) {
  out->clear();
  std::error_code ec;
  fs::directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec);
  if (ec) {
    *error = "cannot read " + dir + ": " + ec.message();
    return false;
  }
  std::vector<DirEntry> dirs, files;
  for (const fs::directory_iterator end; it != end; it.increment(ec)) {
    if (ec) break;
    const std::string name = it->path().filename().string();
    if (name.empty() || name[0] == '.') continue;
    std::error_code e2;
    // is_directory follows links: a link to a folder is a folder to the user.
    if (it->is_directory(e2)) {
      dirs.push_back({name, true, 0});
    } else if (has_extension(name, extensions)) {
      const uintmax_t size = it->file_size(e2);
      files.push_back({name, false, e2 ? 0 : uint64_t(size)});
    }
  }
  if (ec) {
    *error = "cannot read " + dir + ": " + ec.message();
    return false;
  }
  auto by_name = [](const DirEntry& a, const DirEntry& b) { return a.name < b.name; };
  std::sort(dirs.begin(), dirs.end(), by_name);
  std::sort(files.begin(), files.end(), by_name);
  *out = std::move(dirs);
  out->insert(out->end(), files.begin(), files.end());
  return true;
}

std::string starting_directory(const std::string& path) {
  std::error_code ec, e2, e3;
  const fs::path p = (path.empty() ? fs::current_path(ec) : fs::absolute(path, ec)).lexically_normal();
  if (!ec && fs::is_directory(p, e2)) return p.string();
  const fs::path parent = p.parent_path();
  if (!ec && !parent.empty() && fs::is_directory(parent, e3)) return parent.string();
  const fs::path cwd = fs::current_path(ec);
  return ec ? std::string("/") : cwd.string();
}

std::string parent_directory(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.has_filename() == false && p != p.root_path()) p = p.parent_path();  // "a/b/" -> "a/b"
  const fs::path parent = p.parent_path();
  return parent.empty() ? p.string() : parent.string();
}

std::string join_path(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).lexically_normal().string();
}

}  // namespace dfm::gui
