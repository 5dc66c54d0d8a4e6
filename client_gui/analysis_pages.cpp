// The Distance Analysis page and its slice window (§5.10), the Shader page (§5.2.4), and
// the warning shown before a topology edit replaces a custom shader.
#include <GLFW/glfw3.h>  // GL 1.x: the slice texture
#include <imgui.h>
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <glm/gtc/matrix_transform.hpp>

#include "panels.h"

namespace dfm::gui {
namespace {

constexpr const char* kPlanes[] = {"x-y (front)", "y-z (side)", "x-z (ground)"};
constexpr const char* kTransfers[] = {"isocontours", "inside / outside", "stepped"};
constexpr size_t kShaderBufferBytes = 1u << 20;  // the server's limit for a custom shader

v1::Vec3 vec(glm::vec3 v) {
  v1::Vec3 out;
  out.set_x(v.x);
  out.set_y(v.y);
  out.set_z(v.z);
  return out;
}

}  // namespace

v1::SliceRequest Panels::slice_request() const {
  const SliceUi& s = slice_;
  // The preset plane's axes, then yaw about y and pitch about the turned u axis.
  glm::vec3 u(1, 0, 0), v(0, 1, 0);
  if (s.plane == 1) u = glm::vec3(0, 0, -1);
  if (s.plane == 2) v = glm::vec3(0, 0, -1);
  const glm::mat4 yaw = glm::rotate(glm::mat4(1.0f), glm::radians(s.yaw), glm::vec3(0, 1, 0));
  u = glm::vec3(yaw * glm::vec4(u, 0));
  v = glm::vec3(yaw * glm::vec4(v, 0));
  const glm::mat4 pitch = glm::rotate(glm::mat4(1.0f), glm::radians(s.pitch), u);
  v = glm::vec3(pitch * glm::vec4(v, 0));
  v1::SliceRequest req;
  *req.mutable_origin() = vec(glm::vec3(s.origin[0], s.origin[1], s.origin[2]));
  *req.mutable_u() = vec(u * s.half_size);
  *req.mutable_v() = vec(v * s.half_size);
  req.set_width(uint32_t(s.resolution));
  req.set_height(uint32_t(s.resolution));
  req.set_transfer(v1::SliceRequest::Transfer(s.transfer));
  req.set_contour_spacing(s.spacing);
  req.set_range(s.range);
  return req;
}

void Panels::send_slice_overlay() {
  v1::ViewerOverlays& o = viewer_.overlays;
  o.set_show_slice_plane(slice_.in_view);
  if (slice_.in_view) {
    *o.mutable_slice_plane() = slice_request();
  } else {
    o.clear_slice_plane();
  }
  commands_.send_overlays();
  slice_.overlay_sent = true;
}

void Panels::draw_analysis_page() {
  SliceUi& s = slice_;
  bool changed = false;
  ImGui::TextWrapped("A slice plane through the distance field, evaluated by the server's "
                     "CPU evaluator (the renderer's distance function).");
  changed |= ImGui::Combo("Plane", &s.plane, kPlanes, 3);
  changed |= ImGui::DragFloat3("Origin", s.origin, 0.02f);
  changed |= ImGui::SliderFloat("Yaw", &s.yaw, -180.0f, 180.0f, "%.0f deg");
  changed |= ImGui::SliderFloat("Pitch", &s.pitch, -90.0f, 90.0f, "%.0f deg");
  changed |= ImGui::DragFloat("Half size", &s.half_size, 0.02f, 0.05f, 100.0f);
  int transfer = s.transfer - 1;
  if (ImGui::Combo("Transfer", &transfer, kTransfers, 3)) {
    s.transfer = transfer + 1;
    changed = true;
  }
  changed |= ImGui::DragFloat("Contour spacing", &s.spacing, 0.005f, 0.01f, 10.0f);
  changed |= ImGui::DragFloat("Range", &s.range, 0.02f, 0.05f, 100.0f);
  const bool res_changed = ImGui::SliderInt("Resolution", &s.resolution, 32, 1024);
  if (ImGui::Checkbox("Show plane in the 3D view", &s.in_view)) send_slice_overlay();
  ImGui::Checkbox("Show slice view", &s.window);
  if (changed) {
    s.resolution = std::clamp(s.resolution, 32, 1024);
    if (s.in_view) send_slice_overlay();
  }
  s.dirty |= changed || res_changed;
  if (!s.overlay_sent && viewer_.viewer_id) send_slice_overlay();
  // A new slice when the plane or the scene changed, one request at a time.
  if (commands_.known_scene_revision() != s.revision) s.dirty = true;
  if (s.dirty && !s.in_flight && viewer_.viewer_id) {
    s.dirty = false;
    s.in_flight = true;
    const uint64_t revision = commands_.known_scene_revision();
    commands_.request_slice(slice_request(), [this, revision](const grpc::Status& st,
                                                              const v1::SliceResponse& r) {
      SliceUi& s = slice_;
      s.in_flight = false;
      s.revision = revision;
      if (!st.ok()) {
        s.status = "Slice: " + describe_status(st);
        return;
      }
      int w = 0, h = 0, n = 0;
      stbi_uc* rgb = stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(r.png().data()),
                                           int(r.png().size()), &w, &h, &n, 3);
      if (!rgb) {
        s.status = "the slice image did not decode";
        return;
      }
      if (!s.texture) glGenTextures(1, &s.texture);
      glBindTexture(GL_TEXTURE_2D, s.texture);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
      glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
      glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, w, h, 0, GL_RGB, GL_UNSIGNED_BYTE, rgb);
      stbi_image_free(rgb);
      s.tex_w = w;
      s.tex_h = h;
      s.last = r;
      float lo = 0, hi = 0;
      if (r.distances_size()) {
        lo = *std::min_element(r.distances().begin(), r.distances().end());
        hi = *std::max_element(r.distances().begin(), r.distances().end());
      }
      char text[160];
      std::snprintf(text, sizeof text, "%ux%u samples, distance in [%.3g, %.3g], scene rev %llu",
                    r.width(), r.height(), lo, hi, static_cast<unsigned long long>(r.scene_revision()));
      s.status = text;
    });
  }
  ImGui::Separator();
  ImGui::InputText("PNG file", s.png_path, sizeof s.png_path);
  ImGui::SameLine();
  if (ImGui::Button("Save##png")) {
    FILE* f = s.last.png().empty() ? nullptr : std::fopen(s.png_path, "wb");
    const bool ok = f && std::fwrite(s.last.png().data(), 1, s.last.png().size(), f) == s.last.png().size();
    if (f) std::fclose(f);
    commands_.notify(ok ? std::string("saved ") + s.png_path : std::string("cannot write ") + s.png_path, !ok);
  }
  ImGui::InputText("Matrix file", s.matrix_path, sizeof s.matrix_path);
  ImGui::SameLine();
  if (ImGui::Button("Save##matrix")) {
    // gnuplot: plot 'FILE' matrix with image (Fig. 5.19); one row per line, top row first.
    FILE* f = s.last.width() ? std::fopen(s.matrix_path, "w") : nullptr;
    bool ok = f != nullptr;
    for (uint32_t y = 0; ok && y < s.last.height(); ++y) {
      for (uint32_t x = 0; x < s.last.width(); ++x) {
        ok &= std::fprintf(f, x ? " %.6g" : "%.6g", s.last.distances(int(y * s.last.width() + x))) > 0;
      }
      ok &= std::fputc('\n', f) != EOF;
    }
    if (f) ok &= std::fclose(f) == 0;
    commands_.notify(ok ? std::string("saved ") + s.matrix_path : std::string("cannot write ") + s.matrix_path, !ok);
  }
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("gnuplot: plot 'FILE' matrix with image");
  ImGui::TextWrapped("%s", s.status.c_str());
}

void Panels::draw_slice_window() {
  SliceUi& s = slice_;
  if (!s.window || !s.texture) return;
  ImGui::SetNextWindowSize(ImVec2(340, 370), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowPos(ImVec2(20, 60), ImGuiCond_FirstUseEver);
  if (ImGui::Begin("Slice", &s.window)) {
    const ImVec2 avail = ImGui::GetContentRegionAvail();
    const float scale = std::min(avail.x / float(std::max(1, s.tex_w)), avail.y / float(std::max(1, s.tex_h)));
    ImGui::Image(reinterpret_cast<ImTextureID>(static_cast<intptr_t>(s.texture)),
                 ImVec2(float(s.tex_w) * scale, float(s.tex_h) * scale));
    if (ImGui::IsItemHovered() && s.last.width()) {
      // The distance under the cursor.
      const ImVec2 min = ImGui::GetItemRectMin(), max = ImGui::GetItemRectMax();
      const ImVec2 m = ImGui::GetIO().MousePos;
      const int x = std::clamp(int((m.x - min.x) / (max.x - min.x) * float(s.last.width())), 0, int(s.last.width()) - 1);
      const int y = std::clamp(int((m.y - min.y) / (max.y - min.y) * float(s.last.height())), 0, int(s.last.height()) - 1);
      ImGui::SetTooltip("distance %.4f", s.last.distances(y * int(s.last.width()) + x));
    }
  }
  ImGui::End();
}

void Panels::draw_shader_page() {
  ShaderUi& sh = shader_;
  // The generated source follows the scene's topology (and the custom state changes).
  const bool stale = !sh.fetched || commands_.custom_shader_active() != sh.info.custom_active();
  if ((stale || commands_.known_scene_revision() != sh.topology) && !sh.in_flight && viewer_.viewer_id) {
    sh.in_flight = true;
    const uint64_t seen = commands_.known_scene_revision();
    commands_.fetch_shader([this, seen](const grpc::Status& st, const v1::ShaderInfo& info) {
      ShaderUi& sh = shader_;
      sh.in_flight = false;
      sh.topology = seen;
      if (!st.ok()) {
        sh.status = "GetShader: " + describe_status(st);
        sh.status_error = true;
        sh.fetched = true;
        return;
      }
      const bool new_source = !sh.fetched || info.topology_revision() != sh.info.topology_revision() ||
                              info.custom_active() != sh.info.custom_active();
      sh.info = info;
      sh.fetched = true;
      if (new_source) {
        const std::string& src = info.custom_active() ? info.custom_source() : info.generated_source();
        sh.text.assign(kShaderBufferBytes, '\0');
        std::memcpy(sh.text.data(), src.data(), std::min(src.size(), kShaderBufferBytes - 1));
      }
    });
  }
  if (!sh.fetched) {
    ImGui::TextDisabled("fetching the shader...");
    return;
  }
  ImGui::Text("%s; topology %llu, program generation %llu",
              sh.info.custom_active() ? "a custom shader serves" : "the generated shader serves",
              static_cast<unsigned long long>(sh.info.topology_revision()),
              static_cast<unsigned long long>(sh.info.program_generation()));
  const bool allowed = sh.info.custom_allowed();
  if (!allowed) {
    ImGui::TextWrapped("Read-only: the server was started without --allow-custom-shaders.");
  } else {
    ImGui::TextWrapped("Loops are capped at %u iterations per pixel; a frame past %.0f ms is "
                       "abandoned. The next topology edit replaces a custom shader.",
                       sh.info.loop_cap(), sh.info.frame_budget_ms());
  }
  ImGui::BeginDisabled(!allowed);
  if (ImGui::Button("Compile & use")) {
    sh.status = "compiling...";
    sh.status_error = false;
    commands_.set_custom_shader(std::string(sh.text.data()), sh.info.topology_revision(),
                                [this](const grpc::Status& st, const v1::SetCustomShaderResponse& r) {
      ShaderUi& sh = shader_;
      sh.diagnostics.assign(r.diagnostics().begin(), r.diagnostics().end());
      if (!st.ok()) {
        sh.status = "SetCustomShader: " + describe_status(st);
        sh.status_error = true;
        sh.fetched = false;  // likely stale: fetch again
        return;
      }
      sh.status = r.ok() ? "compiled: the custom shader serves"
                         : "did not compile: the previous shader keeps serving";
      sh.status_error = !r.ok();
      if (r.ok()) sh.info = r.shader();
    });
  }
  ImGui::EndDisabled();
  ImGui::SameLine();
  ImGui::BeginDisabled(!sh.info.custom_active());
  if (ImGui::Button("Regenerate")) {
    commands_.regenerate_shader([this](const grpc::Status& st, const v1::ShaderInfo&) {
      shader_.status = st.ok() ? "the generated shader serves again" : "RegenerateShader: " + describe_status(st);
      shader_.status_error = !st.ok();
      shader_.diagnostics.clear();
      shader_.fetched = false;
    });
  }
  ImGui::EndDisabled();
  ImGui::SameLine();
  if (ImGui::Button("Revert text")) {
    const std::string& src = sh.info.custom_active() ? sh.info.custom_source() : sh.info.generated_source();
    sh.text.assign(kShaderBufferBytes, '\0');
    std::memcpy(sh.text.data(), src.data(), std::min(src.size(), kShaderBufferBytes - 1));
  }
  if (!sh.status.empty()) {
    ImGui::TextColored(sh.status_error ? ImVec4(1, 0.4f, 0.4f, 1) : ImVec4(0.6f, 1, 0.6f, 1), "%s",
                       sh.status.c_str());
  }
  for (const v1::ShaderDiagnostic& d : sh.diagnostics) {
    const ImVec4 color = d.severity() == "error" ? ImVec4(1, 0.45f, 0.45f, 1) : ImVec4(1, 0.85f, 0.4f, 1);
    if (d.line()) {
      ImGui::TextColored(color, "line %u: %s", d.line(), d.message().c_str());
    } else {
      ImGui::TextColored(color, "%s", d.message().c_str());
    }
  }
  if (!sh.text.empty()) {
    ImGui::InputTextMultiline("##source", sh.text.data(), sh.text.size(),
                              ImVec2(-1, std::max(200.0f, ImGui::GetContentRegionAvail().y)),
                              allowed ? ImGuiInputTextFlags_AllowTabInput : ImGuiInputTextFlags_ReadOnly);
  }
}

void Panels::draw_topology_warning() {
  if (commands_.confirmation_pending() && !ImGui::IsPopupOpen("Replace the custom shader?")) {
    ImGui::OpenPopup("Replace the custom shader?");
  }
  const bool open = ImGui::BeginPopupModal("Replace the custom shader?", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
  warning_frames_ = open ? warning_frames_ + 1 : 0;
  if (open) {
    ImGui::Text("'%s' changes the scene's structure.", commands_.pending_edit_label().c_str());
    ImGui::Text("The server then generates a new shader, replacing your custom shader.");
    if (ImGui::Button("Go ahead")) {
      commands_.confirm_pending_edit(true);
      ImGui::CloseCurrentPopup();
    }
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) {
      commands_.confirm_pending_edit(false);
      ImGui::CloseCurrentPopup();
    }
    ImGui::EndPopup();
  }
}

}  // namespace dfm::gui
