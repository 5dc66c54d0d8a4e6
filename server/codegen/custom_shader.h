// Custom fragment shaders (§5.2.4 shader panel): a client edits the generated ray-marching
// shader and the server compiles it instead. Two pure pieces live here, with no GL:
//  - guard_custom_shader bounds every loop of the source, so a custom shader cannot spin
//    forever in a pixel (and hang the one render thread, on a software rasterizer with
//    no GPU watchdog). Each `for`, `while` and `do ... while` condition is and-ed with a
//    shared per-invocation counter; after kCustomLoopCap iterations in all, every loop
//    ends. Line numbers are preserved, so the compiler's errors point at the client's
//    lines. Loops hidden in macros (or token pasting) are refused rather than guessed.
//  - parse_compile_log turns a GL compiler's info log into per-line diagnostics; the
//    formats of Mesa, NVIDIA and AMD are recognised, anything else stays one message.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "scene/status.h"

namespace dfm::codegen {

// Loop iterations one fragment invocation may run in all: above the generated shader's
// own worst case (4096 march steps plus shadow and AO loops), far below a hang.
constexpr uint32_t kCustomLoopCap = 1u << 16;
// Largest custom shader source accepted (bytes).
constexpr size_t kMaxCustomShaderBytes = 1u << 20;

// The guarded source, or an error naming the line that could not be guarded.
scene::Result<std::string> guard_custom_shader(const std::string& source,
                                               uint32_t cap = kCustomLoopCap);

struct ShaderDiagnostic {
  int line = 0;         // 1-based line in the submitted source; 0 = unknown
  int column = 0;       // 1-based, 0 = unknown
  std::string severity; // "error", "warning"
  std::string message;
};

std::vector<ShaderDiagnostic> parse_compile_log(const std::string& log);

}  // namespace dfm::codegen
