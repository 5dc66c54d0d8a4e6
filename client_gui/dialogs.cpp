// The connect dialog (address, token, certificate: switching servers at run time) and the
// answers to the file dialog (file_dialog.h) for load, save, import, export and images.
#include <imgui.h>

#include <cmath>
#include <cstdio>

#include "camera_math.h"
#include "panels.h"

namespace dfm::gui {

void Panels::open_file_dialog(const std::string& purpose, FileDialog::Mode mode, const std::string& title,
                              const std::string& path, std::vector<std::string> extensions) {
  file_dialog_.open(purpose, mode, title, path, std::move(extensions));
}

std::string Panels::dialog_name() const {
  if (file_dialog_.is_open()) return "file_" + file_dialog_.purpose();
  if (connect_.open || connect_.open_request) return "connect";
  return "";
}

bool Panels::set_field(const std::string& name, const std::string& text) {
  if (name.rfind("file:", 0) == 0) return file_dialog_.set_field(name, text);
  if (!connect_.open) return false;
  char* field = name == "connect:address" ? connect_.address
                : name == "connect:token" ? connect_.token
                : name == "connect:cert"  ? connect_.certificate
                                          : nullptr;
  if (!field) return false;
  connect_.error.clear();  // as typing in the field does
  const size_t size = name == "connect:cert" ? sizeof connect_.certificate : sizeof connect_.address;
  std::snprintf(field, size, "%s", text.c_str());
  return true;
}

void Panels::draw_dialogs() {
  const auto note = [this](const std::string& n) { note_item(n); };
  draw_connect_dialog();
  // The certificate's dialog is drawn inside the connect dialog (a modal over a modal);
  // every other one here.
  if (file_dialog_.purpose() != "cert" && file_dialog_.draw(note))
    file_chosen(file_dialog_.purpose(), file_dialog_.path());
}

void Panels::draw_connect_dialog() {
  constexpr const char* kId = "Connect to a dfm-server";
  if (connect_.open_request) {
    connect_.open_request = false;
    Connection& c = commands_.connection();
    std::snprintf(connect_.address, sizeof connect_.address, "%s", c.address().c_str());
    std::snprintf(connect_.token, sizeof connect_.token, "%s", c.token().c_str());
    std::snprintf(connect_.certificate, sizeof connect_.certificate, "%s", c.certificate().c_str());
    connect_.error.clear();
    ImGui::OpenPopup(kId);
  }
  ImGui::SetNextWindowSize(ImVec2(520, 0), ImGuiCond_Appearing);
  bool keep = true;
  connect_.open = ImGui::BeginPopupModal(kId, &keep, ImGuiWindowFlags_AlwaysAutoResize);
  if (!connect_.open) return;
  ImGui::TextWrapped("The server's address as dfm-server --listen printed it (HOST:PORT). A server "
                     "off loopback needs its token; a certificate file (PEM) makes the link TLS.");
  ImGui::PushItemWidth(360.0f);
  if (ImGui::InputText("Address", connect_.address, sizeof connect_.address)) connect_.error.clear();
  note_item("connect:address");
  ImGui::InputText("Token", connect_.token, sizeof connect_.token, ImGuiInputTextFlags_Password);
  note_item("connect:token");
  ImGui::InputText("Certificate", connect_.certificate, sizeof connect_.certificate);
  note_item("connect:cert");
  ImGui::PopItemWidth();
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("PEM file of the server's certificate or its CA; empty: plaintext");
  ImGui::SameLine();
  if (ImGui::Button("Browse...##cert")) {
    open_file_dialog("cert", FileDialog::Mode::kOpen, "Choose the server's certificate", connect_.certificate,
                     {".pem", ".crt", ".cer"});
  }
  note_item("connect:browse");
  const std::string problem = check_address(connect_.address);
  // One line, always there, so the buttons below never move.
  if (!connect_.error.empty()) ImGui::TextColored(ImVec4(1, 0.45f, 0.45f, 1), "%s", connect_.error.c_str());
  else if (!problem.empty()) ImGui::TextColored(ImVec4(0.95f, 0.8f, 0.3f, 1), "%s", problem.c_str());
  else ImGui::TextUnformatted("");
  if (ImGui::Button("Connect", ImVec2(120, 0))) {
    std::string error;
    if (!problem.empty()) {
      connect_.error = problem;
    } else if (on_connect && on_connect(connect_.address, connect_.token, connect_.certificate, &error)) {
      keep = false;
    } else {
      connect_.error = error.empty() ? "cannot switch servers" : error;
    }
  }
  note_item("connect:ok");
  ImGui::SameLine();
  if (ImGui::Button("Cancel", ImVec2(120, 0))) keep = false;
  note_item("connect:cancel");
  if (file_dialog_.purpose() == "cert" && file_dialog_.draw([this](const std::string& n) { note_item(n); })) {
    std::snprintf(connect_.certificate, sizeof connect_.certificate, "%s", file_dialog_.path().c_str());
    connect_.error.clear();
  }
  if (!keep) {
    ImGui::CloseCurrentPopup();
    connect_.open = false;
  }
  ImGui::EndPopup();
}

void Panels::file_chosen(const std::string& purpose, const std::string& path) {
  if (purpose == "load") {
    commands_.load_scene(path);
  } else if (purpose == "save") {
    save_path_ = path;
    std::snprintf(save_path_buf_, sizeof save_path_buf_, "%s", path.c_str());
    commands_.save_scene(path);
  } else if (purpose == "import") {
    std::snprintf(mesh_.import_path, sizeof mesh_.import_path, "%s", path.c_str());
  } else if (purpose == "export") {
    std::snprintf(mesh_.export_path, sizeof mesh_.export_path, "%s", path.c_str());
  } else if (purpose == "image") {
    std::snprintf(materials_.image_path, sizeof materials_.image_path, "%s", path.c_str());
  }
}

void Panels::frame_new_import() {
  if (!mesh_job_) return;
  const JobState& job = mesh_job_->state();
  if (job.running || job.error || job.imported_node == 0 || job.imported_node == framed_import_) return;
  // 0.15 units of bunny far from the camera is invisible: show what came in.
  framed_import_ = job.imported_node;
  commands_.select(job.imported_node);
  v1::Camera* cam = viewer_.cell_camera_ptr(viewer_.active_cell);
  if (mesh_.fit_used > 0.0f && cam) {
    // A fitted import's box is known: `fit` on its largest side, standing on y = 0 at
    // the origin. Aim at its middle from where the camera looks now, far enough to see
    // the whole ball around the box. (FrameSelection frames the node's origin, which a
    // grid has on its bottom face here, and comes too close.)
    const float s = mesh_.fit_used;
    const glm::vec3 target(0.0f, 0.5f * s, 0.0f);
    const float radius = 0.5f * s * std::sqrt(3.0f);
    const CameraBasis b = camera_basis(*cam);
    if (cam->projection() == v1::Camera::ORTHOGRAPHIC) {
      const float distance = glm::length(to_glm(cam->eye()) - to_glm(cam->target()));
      set_vec3(cam->mutable_eye(), target - b.forward * distance);
      cam->set_ortho_height(2.4f * radius);
    } else {
      const float half = glm::radians(effective_fov_y(*cam)) * 0.5f;
      set_vec3(cam->mutable_eye(), target - b.forward * (1.1f * radius / std::sin(half)));
    }
    set_vec3(cam->mutable_target(), target);
    commands_.send_cameras(false);
  } else {
    commands_.frame_selection();
  }
}

}  // namespace dfm::gui
