#include "codegen/custom_shader.h"

#include <cctype>
#include <regex>
#include <sstream>

namespace dfm::codegen {
namespace {

bool ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// A cursor over the source that knows about comments and line numbers.
struct Scanner {
  const std::string& s;
  size_t i = 0;

  bool at_end() const { return i >= s.size(); }
  // Skips whitespace and comments; false on an unterminated block comment.
  bool skip_space() {
    while (i < s.size()) {
      if (std::isspace(static_cast<unsigned char>(s[i]))) {
        ++i;
      } else if (s.compare(i, 2, "//") == 0) {
        while (i < s.size() && s[i] != '\n') ++i;
      } else if (s.compare(i, 2, "/*") == 0) {
        const size_t end = s.find("*/", i + 2);
        if (end == std::string::npos) return false;
        i = end + 2;
      } else {
        break;
      }
    }
    return true;
  }
};

int line_of(const std::string& s, size_t pos) {
  int line = 1;
  for (size_t k = 0; k < pos && k < s.size(); ++k) line += s[k] == '\n';
  return line;
}

scene::Status error_at(const std::string& s, size_t pos, const std::string& what) {
  return scene::Status::invalid("custom shader line " + std::to_string(line_of(s, pos)) + ": " +
                                what);
}

// Index of the ')' matching the '(' at `open`, skipping comments; npos if none.
size_t matching_paren(const std::string& s, size_t open) {
  int depth = 0;
  for (size_t k = open; k < s.size(); ++k) {
    if (s.compare(k, 2, "//") == 0) {
      k = s.find('\n', k);
      if (k == std::string::npos) return k;
      continue;
    }
    if (s.compare(k, 2, "/*") == 0) {
      k = s.find("*/", k + 2);
      if (k == std::string::npos) return k;
      ++k;
      continue;
    }
    if (s[k] == '(') ++depth;
    if (s[k] == ')' && --depth == 0) return k;
  }
  return std::string::npos;
}

}  // namespace

scene::Result<std::string> guard_custom_shader(const std::string& source, uint32_t cap) {
  if (source.size() > kMaxCustomShaderBytes) {
    return scene::Status::invalid("custom shader is " + std::to_string(source.size()) +
                                  " bytes; the limit is " + std::to_string(kMaxCustomShaderBytes));
  }
  if (source.find('\0') != std::string::npos) {
    return scene::Status::invalid("custom shader contains a NUL byte");
  }
  const std::string guard = "dfm_loop_guard_step_()";
  std::string out;
  out.reserve(source.size() + 1024);
  // Where the guard's declarations go: after the leading preprocessor block (#version and
  // #extension must come before any other token).
  size_t header_end = std::string::npos;
  bool line_start = true;
  Scanner sc{source};
  size_t copied = 0;
  while (true) {
    const size_t before = sc.i;
    if (!sc.skip_space()) return error_at(source, before, "unterminated /* comment");
    for (size_t k = before; k < sc.i; ++k) line_start = line_start || source[k] == '\n';
    if (sc.at_end()) break;
    const size_t tok = sc.i;
    if (source[tok] == '#') {
      if (!line_start) return error_at(source, tok, "'#' outside a preprocessor directive");
      // A directive runs to the end of its line, with backslash continuations.
      size_t end = tok;
      while (end < source.size() && source[end] != '\n') {
        if (source[end] == '\\' && end + 1 < source.size() && source[end + 1] == '\n') ++end;
        ++end;
      }
      const std::string directive = source.substr(tok, end - tok);
      if (directive.find("##") != std::string::npos) {
        return error_at(source, tok, "token pasting (##) is not allowed in custom shaders");
      }
      static const std::regex loop_word("\\b(for|while|do)\\b");
      if (std::regex_search(directive, loop_word)) {
        return error_at(source, tok,
                        "loops inside preprocessor directives are not allowed in custom "
                        "shaders (the server bounds every loop)");
      }
      sc.i = end;
      line_start = false;
      continue;
    }
    if (header_end == std::string::npos) {
      // The first token that is not a directive: the guard goes before its line.
      header_end = source.rfind('\n', tok);
      header_end = header_end == std::string::npos ? 0 : header_end + 1;
    }
    line_start = false;
    if (!ident_char(source[tok])) {
      ++sc.i;
      continue;
    }
    size_t end = tok;
    while (end < source.size() && ident_char(source[end])) ++end;
    const std::string word = source.substr(tok, end - tok);
    sc.i = end;
    if (word != "for" && word != "while") continue;
    Scanner look{source, end};
    if (!look.skip_space() || look.at_end() || source[look.i] != '(') {
      return error_at(source, tok, "expected '(' after '" + word + "'");
    }
    const size_t open = look.i;
    const size_t close = matching_paren(source, open);
    if (close == std::string::npos) return error_at(source, tok, "unbalanced '(' after '" + word + "'");
    out.append(source, copied, open + 1 - copied);
    const std::string inner = source.substr(open + 1, close - open - 1);
    if (word == "while") {
      out += "(" + inner + ") && " + guard;
    } else {
      // for (init; cond; step): the condition sits between the top-level semicolons.
      int depth = 0;
      size_t first = std::string::npos, second = std::string::npos;
      for (size_t k = 0; k < inner.size(); ++k) {
        if (inner[k] == '(') ++depth;
        if (inner[k] == ')') --depth;
        if (inner[k] == ';' && depth == 0) {
          if (first == std::string::npos) first = k;
          else if (second == std::string::npos) second = k;
        }
      }
      if (second == std::string::npos) return error_at(source, tok, "malformed 'for' header");
      const std::string cond = inner.substr(first + 1, second - first - 1);
      const bool empty = cond.find_first_not_of(" \t\r\n") == std::string::npos;
      out += inner.substr(0, first + 1);
      out += empty ? " " + guard : " (" + cond + ") && " + guard;
      out += inner.substr(second);
    }
    out += ")";
    copied = close + 1;
    sc.i = close + 1;
  }
  out.append(source, copied, std::string::npos);
  if (header_end == std::string::npos) return scene::Status::invalid("custom shader has no code");
  // The declarations, then #line so that the next line keeps its own number (GLSL 3.30
  // and later: "#line n" numbers the following line n).
  const int next_line = line_of(source, header_end);
  const std::string decl = "int dfm_loop_guard_ = 0;\nbool dfm_loop_guard_step_() { return ++dfm_loop_guard_ <= " +
                           std::to_string(cap) + "; }\n#line " + std::to_string(next_line) + "\n";
  // header_end indexes the original source; everything before it was copied unchanged
  // (no loops can precede the first non-directive token), so it is the same offset in out.
  out.insert(header_end, decl);
  return out;
}

std::vector<ShaderDiagnostic> parse_compile_log(const std::string& log) {
  // Mesa:   0:12(5): error: `foo' undeclared
  // NVIDIA: 0(12) : error C1008: undefined variable "foo"
  // AMD:    ERROR: 0:12: 'foo' : undeclared identifier
  // A line may carry a prefix ("fragment shader: " from the renderer).
  static const std::regex mesa(R"((?:^|\s)\d+:(\d+)\((\d+)\):\s*(error|warning)\s*:\s*(.*)$)");
  static const std::regex nvidia(R"((?:^|\s)\d+\((\d+)\)\s*:\s*(error|warning)\s*\w*\s*:\s*(.*)$)");
  static const std::regex amd(R"((?:^|\s)(ERROR|WARNING):\s*\d+:(\d+):\s*(.*)$)");
  std::vector<ShaderDiagnostic> out;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::smatch m;
    ShaderDiagnostic d;
    if (std::regex_search(line, m, mesa)) {
      d.line = std::stoi(m[1]);
      d.column = std::stoi(m[2]);
      d.severity = m[3];
      d.message = m[4];
    } else if (std::regex_search(line, m, nvidia)) {
      d.line = std::stoi(m[1]);
      d.severity = m[2];
      d.message = m[3];
    } else if (std::regex_search(line, m, amd)) {
      d.line = std::stoi(m[2]);
      d.severity = m[1] == "ERROR" ? "error" : "warning";
      d.message = m[3];
    } else {
      d.severity = line.find("warning") != std::string::npos ? "warning" : "error";
      d.message = line;
    }
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace dfm::codegen
