// The Meshes page (§5.11, the thesis's Mesh Generation and Import Slots pages): export a
// box of the scene (or the selection) as a mesh or a .df grid, import a mesh or .df file
// as a distance grid; both as server jobs with a progress bar and Cancel.
#include <imgui.h>

#include <algorithm>
#include <cstdio>

#include "panels.h"

namespace dfm::gui {
namespace {

constexpr const char* kFormats[] = {"OFF", "PLY (binary)", "OBJ", "STL (binary)", "PLY (ascii)",
                                    "STL (ascii)", ".df grid"};
constexpr const char* kExtensions[] = {".off", ".ply", ".obj", ".stl", ".ply", ".stl", ".df"};
constexpr const char* kModes[] = {"Delaunay (CGAL Mesh_3)", "Preview (dual contouring)"};

v1::Vec3 vec3(const float* v) {
  v1::Vec3 out;
  out.set_x(v[0]);
  out.set_y(v[1]);
  out.set_z(v[2]);
  return out;
}

}  // namespace

void Panels::draw_mesh_page() {
  if (!mesh_job_) {
    mesh_job_ = std::make_unique<MeshJob>(commands_.connection());
    // Exports go beside the scene file (--save-path) until the user names a file.
    const size_t slash = save_path_.find_last_of('/');
    if (slash != std::string::npos) {
      std::snprintf(mesh_.export_path, sizeof mesh_.export_path, "%s/scene.off",
                    save_path_.substr(0, slash).c_str());
    }
  }
  MeshUi& m = mesh_;
  const JobState& job = mesh_job_->state();
  ImGui::BeginDisabled(job.running);
  ImGui::TextDisabled("Export");
  ImGui::DragFloat3("Box min", m.box_min, 0.05f);
  ImGui::DragFloat3("Box max", m.box_max, 0.05f);
  if (ImGui::Combo("Format", &m.format, kFormats, 7)) {
    // Keep the file name's extension in step with the format.
    std::string path = m.export_path;
    const size_t dot = path.find_last_of('.');
    if (dot != std::string::npos && path.find('/', dot) == std::string::npos) path.resize(dot);
    path += kExtensions[m.format];
    std::snprintf(m.export_path, sizeof m.export_path, "%s", path.c_str());
  }
  if (m.format != 6) {
    ImGui::Combo("Mode", &m.mode, kModes, 2);
    if (m.mode == 0) {
      ImGui::SliderFloat("Facet angle", &m.facet_angle, 1.0f, 30.0f, "%.0f deg");
      ImGui::DragFloat("Facet size", &m.facet_size, 0.002f, 0.0f, 10.0f, m.facet_size == 0 ? "auto" : "%.3f");
      ImGui::DragFloat("Facet distance", &m.facet_distance, 0.0005f, 0.0f, 1.0f,
                       m.facet_distance == 0 ? "auto" : "%.4f");
    } else {
      ImGui::SliderInt("Resolution##preview", &m.preview_resolution, 16, 512);
    }
  } else {
    ImGui::SliderInt("Samples per unit", &m.samples_per_unit, 1, 256);
  }
  ImGui::Checkbox("Selected object only", &m.selected_only);
  ImGui::InputText("File##export", m.export_path, sizeof m.export_path);
  note_item("meshes:export_path");
  ImGui::SameLine();
  if (ImGui::Button("Browse...##export")) {
    open_file_dialog("export", FileDialog::Mode::kSave, "Export to", m.export_path, {kExtensions[m.format]});
  }
  note_item("meshes:browse_export");
  if (ImGui::Button("Export")) {
    v1::ExportMeshRequest req;
    *req.mutable_box_min() = vec3(m.box_min);
    *req.mutable_box_max() = vec3(m.box_max);
    req.set_format(v1::ExportMeshRequest::Format(m.format));
    req.set_mode(v1::ExportMeshRequest::Mode(m.mode));
    req.set_facet_angle(m.facet_angle);
    req.set_facet_size(m.facet_size);
    req.set_facet_distance(m.facet_distance);
    req.set_preview_resolution(uint32_t(m.preview_resolution));
    req.set_samples_per_unit(uint32_t(m.samples_per_unit));
    if (m.selected_only) req.set_node_id(viewer_.selected);
    mesh_job_->start_export(std::move(req), m.export_path);
  }
  note_item("meshes:export");

  ImGui::Separator();
  ImGui::TextDisabled("Import");
  ImGui::InputText("File##import", m.import_path, sizeof m.import_path);
  if (ImGui::IsItemHovered()) ImGui::SetTooltip("OFF, PLY, OBJ, STL or .df, on this computer");
  note_item("meshes:import_path");
  ImGui::SameLine();
  if (ImGui::Button("Browse...##import")) {
    open_file_dialog("import", FileDialog::Mode::kOpen, "Import a mesh or .df grid", m.import_path,
                     {".off", ".obj", ".ply", ".stl", ".df"});
  }
  note_item("meshes:browse_import");
  ImGui::SliderInt("Resolution", &m.resolution, 16, 512);
  ImGui::SliderFloat("Margin", &m.margin, 0.01f, 0.5f, "%.2f");
  static const char* const kPlacements[] = {"as in the file", "fit: largest side", "scale by"};
  ImGui::Combo("Placement", &m.placement, kPlacements, 3);
  if (ImGui::IsItemHovered())
    ImGui::SetTooltip("fit: scaled so its largest side is this long, standing on the ground at the origin;\n"
                      "scale: every coordinate multiplied");
  if (m.placement == 1) ImGui::DragFloat("Size", &m.fit, 0.01f, 0.01f, 1000.0f, "%.2f units");
  if (m.placement == 2) ImGui::DragFloat("Scale", &m.scale, 0.01f, 0.001f, 1000.0f, "%.3f");
  if (ImGui::Button("Import") && m.import_path[0]) {
    v1::ImportMeshRequest req;
    req.set_resolution(uint32_t(m.resolution));
    req.set_margin(m.margin);
    if (m.placement == 1) req.set_fit(m.fit);
    if (m.placement == 2) req.set_scale(m.scale);
    m.fit_used = m.placement == 1 ? m.fit : 0.0f;
    mesh_job_->start_import(m.import_path, std::move(req));
  }
  note_item("meshes:import");
  ImGui::EndDisabled();

  if (job.running || !job.result.empty()) ImGui::Separator();
  if (job.running) {
    char label[96];
    std::snprintf(label, sizeof label, "%s %.0f%%", job.stage.c_str(), job.progress * 100.0f);
    ImGui::ProgressBar(std::clamp(job.progress, 0.0f, 1.0f), ImVec2(-80.0f, 0.0f), label);
    ImGui::SameLine();
    if (ImGui::Button("Cancel")) mesh_job_->cancel();
  } else if (!job.result.empty()) {
    ImGui::PushStyleColor(ImGuiCol_Text, job.error ? ImVec4(1, 0.45f, 0.45f, 1) : ImVec4(0.6f, 1, 0.6f, 1));
    ImGui::TextWrapped("%s", job.result.c_str());
    ImGui::PopStyleColor();
  }
}

}  // namespace dfm::gui
