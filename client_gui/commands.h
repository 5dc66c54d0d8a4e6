// Everything the GUI asks of the server, in one place: the view controller (mouse, keys),
// the panels and the script runner call these on the UI thread; each one sends its RPC on
// the connection's command thread and applies the answer on the UI thread later. None of
// them blocks.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "connection.h"
#include "scene_mirror.h"
#include "viewer_model.h"

namespace dfm::gui {

// A message for the status bar (and the scene page, for rejected moves).
struct Notice {
  std::string text;
  bool error = false;
  std::chrono::steady_clock::time_point at;
};

// The answer to a click in the modeling view (§5.6, §5.7): a grabbed manipulator handle,
// or a pick.
struct ClickResult {
  bool ok = true;
  v1::ManipulatorHandle handle = v1::HANDLE_NONE;  // != NONE: the drag is a manipulator drag
  uint32_t picked = 0;                             // otherwise: the object now selected
};

class Commands {
 public:
  Commands(Connection& connection, ViewerModel& viewer, SceneMirror& scene,
           CatalogueIndex& catalogue);

  // -- viewer state (UpdateViewer) --
  void set_mode(v1::ViewerMode mode);
  void select(uint32_t id);
  // Sends the cells' cameras; `interacting` during a drag (subsampled frames).
  void send_cameras(bool interacting);
  void send_layout(v1::Layout layout);
  void send_split();  // viewer_.split_x/y: where dual and quad cells divide
  void send_overlays();
  void send_view_modes();  // viewer_.cell_view_mode, all cells
  void send_quality();     // viewer_.quality (anti-aliasing)
  void send_size(int width, int height);
  // After a reconnect: the client's cameras, layout, mode and overlays onto the new viewer.
  void restore_viewer_state();

  // -- picking and manipulators --
  // Mouse-down at frame pixel `p`: tries Manipulate BEGIN when `try_manipulator`, and when
  // that grabs nothing, picks with select = true. One job, so no round trip between them.
  void click(glm::vec2 p, bool try_manipulator, std::function<void(const ClickResult&)> done);
  void manipulate(v1::ManipulateRequest::Phase phase, glm::vec2 p);
  void hover(glm::vec2 p);
  bool manipulators_supported() const { return manipulators_supported_; }
  void frame_selection();

  // -- scene edits --
  void undo();
  void redo();
  void delete_selected();
  // `done`, when given, also sees the answer (the Materials page shows a refusal itself).
  void delete_node(uint32_t id, std::function<void(const grpc::Status&)> done = nullptr);
  void save_scene(const std::string& path);
  // Reads a scene file on this computer and replaces the server's scene with it
  // (LoadScene, one undo step); a refusal is reported in the server's words.
  void load_scene(const std::string& path);
  void add_node(const v1::KindSpec& kind);
  void move_node(uint32_t id, uint32_t new_parent, int index);
  void rename_node(uint32_t id, const std::string& name);
  // A parameter edit; `interactive` while a slider is being dragged (inside a group).
  void set_param(uint32_t id, const std::string& name, const std::vector<float>& value,
                 bool interactive);
  void set_render_setting(const std::string& name, const std::vector<float>& value,
                          bool interactive);
  void begin_group(const std::string& label);
  void end_group();

  // -- materials (§5.2.3, §5.9) --
  // Adds a material node of `type` under Lighting (AddNode kind "material"); the viewer's
  // selection stays: a material is not an object of the view.
  void add_material(int type,
                    std::function<void(const grpc::Status&, const v1::AddNodeResponse&)> done);
  // Reads `path` on the command thread and sends its bytes (AddImage): an image asset and
  // a material of type 1 naming it. A file that cannot be read comes back as
  // INVALID_ARGUMENT with the reason, before anything is sent.
  void add_image(const std::string& path,
                 std::function<void(const grpc::Status&, const v1::AddNodeResponse&)> done);
  // A thumbnail of image asset `asset_id`, at most `max_size` pixels on its longer side.
  void fetch_image(uint32_t asset_id, uint32_t max_size,
                   std::function<void(const grpc::Status&, const v1::ImageData&)> done);
  // What lies under frame pixel `p` of this viewer, without changing the selection (a
  // drop target asks this).
  void pick(glm::vec2 p, std::function<void(const grpc::Status&, const v1::PickResponse&)> done);
  // Sets `param` (material or displacement) of `target` to `material`; `target` is what a
  // pick or the selection names: a primitive takes it itself, a transform or operator
  // passes it to every primitive below it (one undo step). Returns how many objects it
  // set, 0 when `target` holds no primitive.
  int assign_material(uint32_t target, uint32_t material, const std::string& param = "material");
  // The primitives at and below `id` that have the parameter `param`, in tree order.
  std::vector<uint32_t> primitives_below(uint32_t id, const std::string& param) const;

  Connection& connection() { return connection_; }

  // -- distance analysis and the shader panel (§5.10, §5.2.4) --
  void request_slice(v1::SliceRequest req,
                     std::function<void(const grpc::Status&, const v1::SliceResponse&)> done);
  void fetch_shader(std::function<void(const grpc::Status&, const v1::ShaderInfo&)> done);
  void set_custom_shader(std::string source, uint64_t topology,
                         std::function<void(const grpc::Status&, const v1::SetCustomShaderResponse&)> done);
  void regenerate_shader(std::function<void(const grpc::Status&, const v1::ShaderInfo&)> done);
  // Whether a custom shader serves (from the shader calls and SHADER_CHANGED events).
  bool custom_shader_active() const { return custom_shader_active_; }
  void set_custom_shader_active(bool active) { custom_shader_active_ = active; }
  // A topology edit replaces a custom shader: while one serves, such edits wait for the
  // user's answer to a warning (Panels draws it) instead of going out at once.
  bool confirmation_pending() const { return bool(pending_topology_edit_); }
  const std::string& pending_edit_label() const { return pending_edit_label_; }
  void confirm_pending_edit(bool go);

  // -- state for the idle check of scripts --
  // Asks the server for the viewer's state revision and the scene revision, so a frame can
  // be checked against the truth rather than against what this client sent.
  void sync(std::function<void()> done);
  uint64_t known_scene_revision() const { return known_scene_revision_; }
  void saw_scene_revision(uint64_t r) { known_scene_revision_ = std::max(known_scene_revision_, r); }

  void on_new_session();  // forget what the previous server could not do
  void notify(std::string text, bool error);
  const Notice& notice() const { return notice_; }
  // The reason of the last refused MoveNode, for the scene page.
  const std::string& move_error() const { return move_error_; }
  void clear_move_error() { move_error_.clear(); }
  std::string last_saved_path() const { return last_saved_path_; }

 private:
  v1::UpdateViewerRequest update_request() const;
  void send_update(const std::string& key, v1::UpdateViewerRequest req);
  v1::EditOrigin origin(bool interactive) const;
  // Common handling of an EditResponse: the revision, or the error in words.
  void edit_done(const std::string& what, const grpc::Status& st, uint64_t revision);
  void manipulate_failed(const grpc::Status& st);

  Connection& connection_;
  ViewerModel& viewer_;
  SceneMirror& scene_;
  CatalogueIndex& catalogue_;
  bool manipulators_supported_ = true;
  bool frame_selection_supported_ = true;
  uint64_t known_scene_revision_ = 0;
  Notice notice_;
  std::string move_error_;
  std::string last_saved_path_;
  bool custom_shader_active_ = false;
  std::function<void()> pending_topology_edit_;
  std::string pending_edit_label_;
  // Runs `edit` now, or after the warning when a custom shader serves.
  void topology_edit(const std::string& label, std::function<void()> edit);
};

}  // namespace dfm::gui
