// The ImGui parts of the main window (§5.2, Fig. 5.1b): the tool bar on top, the settings
// panel on the right with its pages (Viewport & Camera, Scene, Ray Marching, Lighting,
// Materials, ...) and the status bar at the bottom. What remains in the middle is the modeling view, drawn by
// App. Panels only read the models and call Commands; they own the state of widgets in
// mid-edit (a slider being dragged is one undo group, §5.4.2).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "commands.h"
#include "connection.h"
#include "file_dialog.h"
#include "gui_jobs.h"
#include "scene_mirror.h"
#include "viewer_model.h"
#include "viewport.h"

namespace dfm::gui {

// What the status bar shows about the stream.
struct FrameStats {
  double fps = 0.0;           // frames shown per second, over the last second
  int width = 0, height = 0;  // of the last frame (smaller while interacting)
  bool reduced = false;
  double render_ms = 0.0;
  uint64_t frames = 0;
  std::string program_error;
  // What the status bar says instead of the frame rate when frames do not flow: "idle -
  // last frame 12 ms", "compiling... 1.2 s", "rendering...", "importing 40%"; empty while
  // frames come (the fps then).
  std::string activity;
};

class Panels {
 public:
  Panels(Commands& commands, ViewerModel& viewer, SceneMirror& scene, CatalogueIndex& catalogue,
         std::string& save_path);

  // Draws everything for one UI frame; returns the rectangle left for the modeling view.
  Rect draw(const glm::vec2& window_size, const LinkStatus& link, const std::string& address,
            const FrameStats& stats, v1::ViewerMode effective_mode);
  // Brings a settings page to the front on the next frame (0 Viewport & Camera, 1 Scene,
  // 2 Ray Marching, 3 Lighting, 4 Distance Analysis, 5 Shader, 6 Meshes, 7 Materials).
  void show_page(int page) { page_request_ = page; }
  // The page whose contents the last draw drew (show_page's numbering), -1 before the first.
  int page_shown() const { return page_shown_; }
  // The warning before a topology edit replaces a custom shader was drawn visibly by the
  // last draw.
  bool warning_shown() const { return warning_frames_ >= 2; }
  // The Meshes page's job, or nullptr before the page was first drawn.
  const MeshJob* mesh_job() const { return mesh_job_.get(); }
  // Where the frame was drawn last UI frame (window pixels -> frame pixels): a material
  // dropped on the view is picked there.
  void set_frame_mapping(const FrameMapping& mapping) { mapping_ = mapping; }
  // Rectangles (window pixels) of the named widgets the last draw showed, for scripts
  // (ui_press, ui_where): "page:Lighting", "param:radius", "Connect...", ...
  const std::map<std::string, Rect>& ui_items() const { return ui_items_; }
  // Page buttons drawn narrower than their label or past the panel's edge last draw.
  int pages_clipped() const { return pages_clipped_; }
  // The connect dialog's Connect (App::switch_server): false, with the reason it shows.
  std::function<bool(const std::string& address, const std::string& token, const std::string& certificate,
                     std::string* error)>
      on_connect;
  // Scripts (ui_set): a named text field of an open dialog ("connect:address",
  // "connect:token", "connect:cert", "file:name", "file:dir"). False when not open.
  bool set_field(const std::string& name, const std::string& text);
  // The dialog in front: "connect", "file_load", "file_save", "file_import", ...; "" none.
  std::string dialog_name() const;

 private:
  // Which server value a parameter widget edits.
  struct Target {
    bool render_setting = false;
    uint32_t node = 0;
    std::string node_name;
  };

  float draw_toolbar(float width);
  float draw_status_bar(const glm::vec2& window_size, const LinkStatus& link,
                        const std::string& address, const FrameStats& stats,
                        v1::ViewerMode effective_mode);
  void draw_settings(const Rect& area);
  void draw_viewport_page();
  void draw_scene_page();
  void draw_tree(uint32_t id, int depth);
  void draw_properties(uint32_t id);
  void draw_render_page();
  void draw_lighting_page();
  // analysis_pages.cpp: the Distance Analysis page with its slice window (§5.10), the
  // Shader page (§5.2.4) and the warning before a topology edit replaces a custom shader.
  void draw_analysis_page();
  void draw_slice_window();
  void send_slice_overlay();
  v1::SliceRequest slice_request() const;
  void draw_shader_page();
  void draw_topology_warning();
  void draw_mesh_page();  // mesh_page.cpp: import and export (§5.11)
  // dialogs.cpp: the connect dialog and the file dialog's requests and answers.
  void draw_dialogs();
  void draw_connect_dialog();
  void open_file_dialog(const std::string& purpose, FileDialog::Mode mode, const std::string& title,
                        const std::string& path, std::vector<std::string> extensions);
  void file_chosen(const std::string& purpose, const std::string& path);
  // A finished import: select the new object and frame it in the active viewport.
  void frame_new_import();
  // materials_page.cpp: the Materials page (§5.2.3, §5.9) and the modeling view as the
  // target of a material dragged out of it.
  void draw_materials_page();
  void draw_material_row(const v1::Node& material);
  void draw_material_editor(const v1::Node& material);
  void draw_view_drop_target(const Rect& view);
  void drop_material(uint32_t material, glm::vec2 window_pos);
  // The material nodes under Lighting, in order; those of type 1 (images) only when asked.
  std::vector<const v1::Node*> materials(bool images_only) const;
  // A GL texture with the thumbnail of image asset `asset` (fetched once), or 0 while it
  // is on its way or when it could not be had.
  unsigned int thumbnail(uint32_t asset);
  // Parameters with a small set of meanings get a combo instead of a number; false when
  // `spec` is not one of them.
  bool choice_widget(const v1::ParamSpec& spec, const char* label, std::vector<float>* value,
                     bool* changed);
  void draw_add_menu();
  // One parameter, with the widget its catalogue type asks for; edits go live.
  void param_widget(const v1::ParamSpec& spec, const v1::Param* current, const Target& target);
  // A render setting's widget (SetRenderSettings), with its current value.
  void render_setting_widget(const v1::ParamSpec& spec);
  void finish_stale_edit();
  // The identifier and the doc of a parameter, as the hovered widget's tooltip.
  void param_tooltip(const v1::ParamSpec& spec);
  // Records the last item's rectangle under `name` (ui_items).
  void note_item(const std::string& name);

  Commands& commands_;
  ViewerModel& viewer_;
  SceneMirror& scene_;
  CatalogueIndex& catalogue_;
  std::string& save_path_;
  FrameMapping mapping_;

  float panel_width_ = 400.0f;
  int current_page_ = 0;
  int pages_clipped_ = 0;
  std::map<std::string, Rect> ui_items_;
  int page_request_ = -1;
  int page_shown_ = -1;
  // Consecutive draws that drew the warning: ImGui lays out an auto-resizing popup unseen
  // on its first frame and shows it from the second.
  int warning_frames_ = 0;
  char save_path_buf_[512] = {};
  char rename_buf_[129] = {};
  uint32_t rename_for_ = 0;

  // The widget being dragged: its value is the client's until release, so late echoes
  // of earlier steps from the event stream cannot pull the slider back.
  std::string edit_key_;
  std::vector<float> edit_value_;
  glm::vec3 edit_euler_{0.0f};
  bool edit_seen_ = false;  // the edited widget was drawn this frame
  bool group_open_ = false;
  bool camera_edit_ = false;  // a camera widget is being dragged

  struct SliceUi {
    int plane = 0;                 // 0 x-y (front), 1 y-z (side), 2 x-z (ground)
    float origin[3] = {0, 0.5f, 0};
    float yaw = 0, pitch = 0;      // degrees, turning the plane from its preset
    float half_size = 3.0f;
    int resolution = 256;
    int transfer = 2;              // SliceRequest.Transfer: 1 isocontours .. 3 stepped
    float spacing = 0.25f, range = 2.0f;
    bool in_view = true;           // the plane drawn in the 3D view
    bool window = true;            // the slice view window
    bool dirty = true, in_flight = false;
    uint64_t revision = 0;         // scene revision of the slice shown
    unsigned int texture = 0;
    int tex_w = 0, tex_h = 0;
    v1::SliceResponse last;
    char png_path[512] = "slice.png";
    char matrix_path[512] = "slice.txt";
    std::string status;
    bool overlay_sent = false;
  } slice_;
  struct ShaderUi {
    bool fetched = false, in_flight = false;
    uint64_t topology = 0;         // of the generated source shown
    v1::ShaderInfo info;
    std::vector<char> text;        // the editor's buffer
    std::vector<v1::ShaderDiagnostic> diagnostics;
    std::string status;
    bool status_error = false;
  } shader_;
  struct MeshUi {
    float box_min[3] = {-3, -0.5f, -3}, box_max[3] = {3, 3, 3};
    int format = 0;              // ExportMeshRequest.Format
    int mode = 0;                // ExportMeshRequest.Mode
    float facet_angle = 30, facet_size = 0, facet_distance = 0;
    int preview_resolution = 128, samples_per_unit = 32;
    bool selected_only = false;
    char export_path[512] = "scene.off";
    char import_path[512] = "";
    int resolution = 128;
    float margin = 0.1f;
    int placement = 1;           // 0 as in the file, 1 fit (largest side), 2 scale
    float fit = 2.0f, scale = 1.0f;
    float fit_used = 0.0f;       // of the import running or last run (0: not fitted)
  } mesh_;
  std::unique_ptr<MeshJob> mesh_job_;
  uint32_t framed_import_ = 0;   // the imported node last framed (frame_new_import)
  FileDialog file_dialog_;
  struct ConnectUi {
    bool open_request = false, open = false;
    char address[256] = "", token[256] = "", certificate[512] = "";
    std::string error;
  } connect_;
  struct MaterialsUi {
    uint32_t selected = 0;         // the material the editor shows
    char image_path[512] = "";
    bool loading = false;          // an AddImage in flight
    std::string error;             // the server's refusal, shown in red
    std::string status;            // the last outcome, shown plainly
    struct Thumb {
      enum class State { kPending, kReady, kFailed } state = State::kPending;
      unsigned int texture = 0;
    };
    std::map<uint32_t, Thumb> thumbs;  // by image asset id; assets never change
    uint32_t thumbs_viewer = 0;        // failed fetches are retried on a new session
  } materials_;
};

}  // namespace dfm::gui
