#include "commands.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>

namespace dfm::gui {
namespace {

using Code = grpc::StatusCode;

uint32_t pixel(float v) { return v <= 0.0f ? 0u : uint32_t(std::floor(v)); }

bool is_structural(uint32_t id) { return id == kRootId || id == kDistanceFieldId || id == kLightingId; }

}  // namespace

Commands::Commands(Connection& connection, ViewerModel& viewer, SceneMirror& scene,
                   CatalogueIndex& catalogue)
    : connection_(connection), viewer_(viewer), scene_(scene), catalogue_(catalogue) {}

void Commands::notify(std::string text, bool error) {
  if (error) std::fprintf(stderr, "dfm-gui: %s\n", text.c_str());
  notice_ = {std::move(text), error, std::chrono::steady_clock::now()};
}

void Commands::on_new_session() {
  manipulators_supported_ = true;
  frame_selection_supported_ = true;
  known_scene_revision_ = 0;
}

v1::EditOrigin Commands::origin(bool interactive) const {
  v1::EditOrigin o;
  o.set_viewer_id(viewer_.viewer_id);
  o.set_interactive(interactive);
  return o;
}

v1::UpdateViewerRequest Commands::update_request() const {
  v1::UpdateViewerRequest req;
  req.set_viewer_id(viewer_.viewer_id);
  return req;
}

void Commands::send_update(const std::string& key, v1::UpdateViewerRequest req) {
  if (!viewer_.viewer_id) return;  // not connected: the state is sent on (re)connect
  connection_.call(key, &Stub::UpdateViewer, std::move(req),
                   [this](const grpc::Status& st, const v1::ViewerState& state) {
                     if (st.ok()) {
                       if (state.viewer_id() == viewer_.viewer_id) viewer_.take_server_state(state);
                     } else if (st.error_code() != Code::UNAVAILABLE) {
                       notify("UpdateViewer: " + describe_status(st), true);
                     }
                   });
}

void Commands::set_mode(v1::ViewerMode mode) {
  viewer_.mode = mode;
  v1::UpdateViewerRequest req = update_request();
  req.set_set_mode(true);
  req.set_mode(mode);
  send_update("mode", std::move(req));
}

void Commands::select(uint32_t id) {
  viewer_.selected = id;
  v1::UpdateViewerRequest req = update_request();
  req.set_set_selected(true);
  req.set_selected(id);
  send_update("select", std::move(req));
}

void Commands::send_cameras(bool interacting) {
  v1::UpdateViewerRequest req = update_request();
  req.set_set_cameras(true);
  for (const v1::Camera& c : viewer_.cell_cameras()) *req.add_cameras() = c;
  req.set_interacting(interacting);
  // One key for both: the release (interacting = false) replaces a drag step still queued.
  send_update("cameras", std::move(req));
}

void Commands::send_layout(v1::Layout layout) {
  viewer_.layout = layout;
  v1::UpdateViewerRequest req = update_request();
  req.set_set_layout(true);
  req.set_layout(layout);
  // Cameras travel with the layout: a quad layout needs four.
  req.set_set_cameras(true);
  for (const v1::Camera& c : viewer_.cell_cameras()) *req.add_cameras() = c;
  send_update("layout", std::move(req));
}

void Commands::send_split() {
  v1::UpdateViewerRequest req = update_request();
  req.set_set_split(true);
  req.set_split_x(viewer_.split_x);
  req.set_split_y(viewer_.split_y);
  send_update("split", std::move(req));
}

void Commands::send_overlays() {
  v1::UpdateViewerRequest req = update_request();
  req.set_set_overlays(true);
  *req.mutable_overlays() = viewer_.overlays;
  send_update("overlays", std::move(req));
}

void Commands::send_view_modes() {
  v1::UpdateViewerRequest req = update_request();
  req.set_set_view_modes(true);
  for (v1::ViewMode m : viewer_.cell_view_mode) req.add_view_modes(m);
  send_update("view_modes", std::move(req));
}

void Commands::send_quality() {
  v1::UpdateViewerRequest req = update_request();
  req.set_set_quality(true);
  *req.mutable_quality() = viewer_.quality;
  send_update("quality", std::move(req));
}

void Commands::send_size(int width, int height) {
  viewer_.width = width;
  viewer_.height = height;
  v1::UpdateViewerRequest req = update_request();
  req.set_set_size(true);
  req.set_width(uint32_t(width));
  req.set_height(uint32_t(height));
  send_update("size", std::move(req));
}

void Commands::restore_viewer_state() {
  v1::UpdateViewerRequest req = update_request();
  req.set_set_size(true);
  req.set_width(uint32_t(std::max(1, viewer_.width)));
  req.set_height(uint32_t(std::max(1, viewer_.height)));
  req.set_set_layout(true);
  req.set_layout(viewer_.layout);
  req.set_set_cameras(true);
  for (const v1::Camera& c : viewer_.cell_cameras()) *req.add_cameras() = c;
  req.set_set_mode(true);
  req.set_mode(viewer_.mode);
  req.set_set_overlays(true);
  *req.mutable_overlays() = viewer_.overlays;
  req.set_set_split(true);
  req.set_split_x(viewer_.split_x);
  req.set_split_y(viewer_.split_y);
  req.set_set_view_modes(true);
  for (v1::ViewMode m : viewer_.cell_view_mode) req.add_view_modes(m);
  if (viewer_.quality.supersample() > 1) {  // else the server's default is the same
    req.set_set_quality(true);
    *req.mutable_quality() = viewer_.quality;
  }
  send_update("restore", std::move(req));
}

// ---------------------------------------------------------------------------------------

void Commands::manipulate_failed(const grpc::Status& st) {
  if (st.error_code() == Code::UNIMPLEMENTED) {
    if (manipulators_supported_)
      notify("this server does not implement Manipulate yet: clicks only pick", true);
    manipulators_supported_ = false;
  } else if (st.error_code() != Code::UNAVAILABLE) {
    notify("Manipulate: " + describe_status(st), true);
  }
}

void Commands::click(glm::vec2 p, bool try_manipulator,
                     std::function<void(const ClickResult&)> done) {
  if (!viewer_.viewer_id) {
    done(ClickResult{false});
    return;
  }
  v1::ManipulateRequest begin;
  begin.set_viewer_id(viewer_.viewer_id);
  begin.set_phase(v1::ManipulateRequest::BEGIN);
  begin.set_x(p.x);
  begin.set_y(p.y);
  v1::PickRequest pick;
  pick.set_viewer_id(viewer_.viewer_id);
  pick.set_x(pixel(p.x));
  pick.set_y(pixel(p.y));
  pick.set_select(true);
  try_manipulator = try_manipulator && manipulators_supported_;
  connection_.submit("", [this, begin, pick, try_manipulator, done](Stub& stub) {
    grpc::Status manip_status;
    v1::ManipulateResponse grabbed;
    if (try_manipulator) {
      manip_status = connection_.invoke(stub, &Stub::Manipulate, begin, &grabbed);
      if (manip_status.ok() && grabbed.handle() != v1::HANDLE_NONE) {
        connection_.post_ui([this, grabbed, done] {
          viewer_.active = grabbed.handle();
          saw_scene_revision(grabbed.revision());
          done(ClickResult{true, grabbed.handle(), 0});
        });
        return;
      }
    }
    v1::PickResponse picked;
    const grpc::Status st = connection_.invoke(stub, &Stub::Pick, pick, &picked);
    connection_.post_ui([this, manip_status, st, picked, done] {
      if (!manip_status.ok()) manipulate_failed(manip_status);
      ClickResult r;
      r.ok = st.ok();
      if (st.ok()) {
        viewer_.selected = picked.node_id();
        r.picked = picked.node_id();
      } else if (st.error_code() != Code::UNAVAILABLE) {
        notify("Pick: " + describe_status(st), true);
      }
      done(r);
    });
  });
}

void Commands::manipulate(v1::ManipulateRequest::Phase phase, glm::vec2 p) {
  if (!viewer_.viewer_id || !manipulators_supported_) return;
  v1::ManipulateRequest req;
  req.set_viewer_id(viewer_.viewer_id);
  req.set_phase(phase);
  req.set_x(p.x);
  req.set_y(p.y);
  // Only drag steps and hovers may be merged; BEGIN, END and CANCEL are each kept.
  const char* key = phase == v1::ManipulateRequest::DRAG    ? "manipulate-drag"
                    : phase == v1::ManipulateRequest::HOVER ? "manipulate-hover"
                                                            : "";
  connection_.call(key, &Stub::Manipulate, std::move(req),
                   [this, phase](const grpc::Status& st, const v1::ManipulateResponse& r) {
                     if (!st.ok()) {
                       manipulate_failed(st);
                       return;
                     }
                     saw_scene_revision(r.revision());
                     if (phase == v1::ManipulateRequest::HOVER) viewer_.hovered = r.handle();
                     if (phase == v1::ManipulateRequest::END || phase == v1::ManipulateRequest::CANCEL)
                       viewer_.active = v1::HANDLE_NONE;
                   });
}

void Commands::hover(glm::vec2 p) { manipulate(v1::ManipulateRequest::HOVER, p); }

void Commands::frame_selection() {
  if (!viewer_.viewer_id) return;
  if (!viewer_.selected) {
    notify("F frames the selection: nothing is selected", false);
    return;
  }
  v1::FrameSelectionRequest req;
  req.set_viewer_id(viewer_.viewer_id);
  req.set_camera_index(uint32_t(std::clamp(viewer_.active_cell, 0, ViewerModel::kMaxCells - 1)));
  const int cell = int(req.camera_index());
  connection_.call("", &Stub::FrameSelection, std::move(req),
                   [this, cell](const grpc::Status& st, const v1::ViewerState& state) {
                     if (!st.ok()) {
                       if (st.error_code() == Code::UNIMPLEMENTED)
                         notify("this server does not implement FrameSelection yet", true);
                       else
                         notify("FrameSelection: " + describe_status(st), true);
                       return;
                     }
                     viewer_.take_server_state(state);
                     if (cell < state.cameras_size()) {
                       if (v1::Camera* c = viewer_.cell_camera_ptr(cell)) *c = state.cameras(cell);
                     }
                   });
}

// ---------------------------------------------------------------------------------------

void Commands::edit_done(const std::string& what, const grpc::Status& st, uint64_t revision) {
  if (st.ok()) {
    saw_scene_revision(revision);
    return;
  }
  notify(what + ": " + describe_status(st), true);
}

void Commands::undo() {
  v1::UndoRequest req;
  *req.mutable_origin() = origin(false);
  connection_.call("", &Stub::Undo, std::move(req),
                   [this](const grpc::Status& st, const v1::UndoResponse& r) {
                     if (st.ok()) {
                       saw_scene_revision(r.revision());
                       notify("Undo " + r.label(), false);
                     } else {
                       notify("Undo: " + describe_status(st), st.error_code() != Code::FAILED_PRECONDITION);
                     }
                   });
}

void Commands::redo() {
  v1::RedoRequest req;
  *req.mutable_origin() = origin(false);
  connection_.call("", &Stub::Redo, std::move(req),
                   [this](const grpc::Status& st, const v1::UndoResponse& r) {
                     if (st.ok()) {
                       saw_scene_revision(r.revision());
                       notify("Redo " + r.label(), false);
                     } else {
                       notify("Redo: " + describe_status(st), st.error_code() != Code::FAILED_PRECONDITION);
                     }
                   });
}

void Commands::delete_selected() {
  if (!viewer_.selected) {
    notify("Delete: nothing is selected", false);
    return;
  }
  // Deleting an object takes the transforms and operators that exist only for it along
  // (a rigid transform may not be left without children): the user deletes "the ball",
  // not "the ball but keep its empty placement".
  uint32_t target = viewer_.selected;
  for (const v1::Node* n = scene_.find(target); n;) {
    const v1::Node* parent = scene_.find(n->parent());
    if (!parent || is_structural(parent->id())) break;
    const v1::KindSpec* kind = catalogue_.find(parent->kind());
    if (!kind || parent->children_size() > kind->min_children()) break;
    target = parent->id();
    n = parent;
  }
  delete_node(target);
}

void Commands::topology_edit(const std::string& label, std::function<void()> edit) {
  if (!custom_shader_active_) return edit();
  pending_edit_label_ = label;
  pending_topology_edit_ = std::move(edit);
}

void Commands::confirm_pending_edit(bool go) {
  std::function<void()> edit = std::move(pending_topology_edit_);
  pending_topology_edit_ = nullptr;
  if (go && edit) edit();
  if (!go) notify(pending_edit_label_ + ": cancelled, the custom shader stays", false);
}

void Commands::request_slice(
    v1::SliceRequest req, std::function<void(const grpc::Status&, const v1::SliceResponse&)> done) {
  connection_.call("slice", &Stub::Slice, std::move(req), std::move(done));
}

void Commands::fetch_shader(std::function<void(const grpc::Status&, const v1::ShaderInfo&)> done) {
  connection_.call("shader", &Stub::GetShader, v1::GetShaderRequest(),
                   [this, done](const grpc::Status& st, const v1::ShaderInfo& info) {
                     if (st.ok()) custom_shader_active_ = info.custom_active();
                     done(st, info);
                   });
}

void Commands::set_custom_shader(
    std::string source, uint64_t topology,
    std::function<void(const grpc::Status&, const v1::SetCustomShaderResponse&)> done) {
  v1::SetCustomShaderRequest req;
  req.set_source(std::move(source));
  req.set_topology_revision(topology);
  connection_.call("", &Stub::SetCustomShader, std::move(req),
                   [this, done](const grpc::Status& st, const v1::SetCustomShaderResponse& r) {
                     if (st.ok()) custom_shader_active_ = r.shader().custom_active();
                     done(st, r);
                   }, std::chrono::milliseconds(60000));
}

void Commands::regenerate_shader(std::function<void(const grpc::Status&, const v1::ShaderInfo&)> done) {
  connection_.call("", &Stub::RegenerateShader, v1::RegenerateShaderRequest(),
                   [this, done](const grpc::Status& st, const v1::ShaderInfo& info) {
                     if (st.ok()) custom_shader_active_ = info.custom_active();
                     done(st, info);
                   });
}

void Commands::delete_node(uint32_t id, std::function<void(const grpc::Status&)> done) {
  if (is_structural(id)) {
    notify("the scene root, Distance Field and Lighting cannot be deleted", true);
    if (done) done(grpc::Status(Code::INVALID_ARGUMENT, "the scene root, Distance Field and Lighting stay"));
    return;
  }
  if (custom_shader_active_) {
    return topology_edit("Delete", [this, id, done] {
      custom_shader_active_ = false;  // the server replaces it with this edit
      delete_node(id, done);
    });
  }
  v1::DeleteNodeRequest req;
  req.set_id(id);
  req.set_subtree(true);
  *req.mutable_origin() = origin(false);
  const uint32_t selected = viewer_.selected;
  const v1::Node* doomed = scene_.find(id);
  const std::string name = doomed ? doomed->name() : "node " + std::to_string(id);
  const bool takes_selection = selected && scene_.is_ancestor_or_self(id, selected);
  connection_.call("", &Stub::DeleteNode, std::move(req),
                   [this, selected, takes_selection, name, done](const grpc::Status& st,
                                                                 const v1::EditResponse& r) {
                     edit_done("Delete", st, r.revision());
                     if (st.ok()) notify("deleted " + name, false);
                     if (st.ok() && takes_selection && viewer_.selected == selected) select(0);
                     if (done) done(st);
                   });
}

void Commands::save_scene(const std::string& path) {
  // The file is written on the command thread too: a slow disk must not stall the UI. It
  // streams in chunks (SaveSceneStream: no message-size cap) into PATH.part, renamed over
  // PATH once whole, so a failed save never leaves a torn file where the old one was.
  connection_.submit("", [this, path](Stub& stub) {
    const std::string part = path + ".part";
    std::string error;
    FILE* f = std::fopen(part.c_str(), "wb");
    if (!f) error = "cannot write " + part + ": " + std::strerror(errno);
    bool last = false;
    const grpc::Status st = error.empty() ? connection_.with_context(Connection::kFileDeadline, [&](grpc::ClientContext* ctx) {
      std::unique_ptr<grpc::ClientReader<v1::SceneFileChunk>> reader = stub.SaveSceneStream(ctx, v1::SaveSceneRequest());
      v1::SceneFileChunk chunk;
      while (reader->Read(&chunk)) {
        if (error.empty() && std::fwrite(chunk.data().data(), 1, chunk.data().size(), f) != chunk.data().size())
          error = "cannot write " + part + ": " + std::strerror(errno);
        if (!error.empty()) ctx->TryCancel();  // nothing more to write to
        last = last || chunk.last();
      }
      return reader->Finish();
    }) : grpc::Status::OK;
    if (f && std::fclose(f) != 0 && error.empty()) error = "cannot write " + part + ": " + std::strerror(errno);
    if (error.empty() && !st.ok()) error = "SaveSceneStream: " + describe_status(st);
    if (error.empty() && !last) error = "SaveSceneStream ended before the last chunk";
    if (error.empty() && std::rename(part.c_str(), path.c_str()) != 0)
      error = "cannot rename " + part + " to " + path + ": " + std::strerror(errno);
    if (!error.empty() && f) std::remove(part.c_str());
    connection_.post_ui([this, path, error] {
      if (error.empty()) {
        last_saved_path_ = path;
        notify("saved " + path, false);
      } else {
        notify(error, true);
      }
    });
  });
}

void Commands::load_scene(const std::string& path) {
  if (custom_shader_active_) {
    return topology_edit("Load scene", [this, path] {
      custom_shader_active_ = false;
      load_scene(path);
    });
  }
  const v1::EditOrigin from = origin(false);
  // Read on the command thread, like save_scene's write, and sent in chunks
  // (LoadSceneStream: no message-size cap; the file loads when the stream ends).
  connection_.submit("", [this, path, from](Stub& stub) {
    std::string error;
    uint64_t revision = 0;
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) error = "cannot open " + path + ": " + std::strerror(errno);
    if (f) {
      v1::EditResponse resp;
      const grpc::Status st = connection_.with_context(Connection::kFileDeadline, [&](grpc::ClientContext* ctx) {
        std::unique_ptr<grpc::ClientWriter<v1::LoadSceneChunk>> writer = stub.LoadSceneStream(ctx, &resp);
        v1::LoadSceneChunk chunk;
        *chunk.mutable_origin() = from;
        if (std::fseek(f, 0, SEEK_END) == 0) {
          const long size = std::ftell(f);
          if (size >= 0) chunk.set_total_bytes(uint64_t(size));
          std::rewind(f);
        }
        std::string buf(size_t(1) << 20, '\0');
        bool sent = false;
        for (size_t n; (n = std::fread(buf.data(), 1, buf.size(), f)) > 0;) {
          chunk.set_data(buf.data(), n);
          if (!writer->Write(chunk)) break;  // the server refused; Finish says why
          chunk.Clear();
          sent = true;
        }
        if (std::ferror(f)) {
          error = "cannot read " + path;
          ctx->TryCancel();  // load nothing rather than part of the file
        } else if (!sent) {
          (void)writer->Write(chunk);  // an empty file: the server says what is wrong with it
        }
        writer->WritesDone();
        return writer->Finish();
      });
      std::fclose(f);
      if (error.empty() && !st.ok()) error = "LoadSceneStream: " + describe_status(st);
      revision = resp.revision();
    }
    connection_.post_ui([this, path, error, revision] {
      if (!error.empty()) return notify(error, true);
      saw_scene_revision(revision);
      select(0);  // the loaded scene's ids are not the old ones
      notify("loaded " + path, false);
    });
  });
}

void Commands::add_node(const v1::KindSpec& kind) {
  if (custom_shader_active_) {
    return topology_edit("Add " + kind.display_name(), [this, kind] {
      custom_shader_active_ = false;
      add_node(kind);
    });
  }
  v1::AddNodeRequest req;
  req.set_kind(kind.kind());
  req.set_index(-1);
  *req.mutable_origin() = origin(false);
  const bool wraps = kind.category() == v1::NODE_CATEGORY_TRANSFORM ||
                     kind.category() == v1::NODE_CATEGORY_OPERATOR;
  // A transform or operator added with an object selected wraps it (§5.4.2); otherwise the
  // server puts the node under "Distance Field" (or "Lighting" for a light).
  if (wraps && viewer_.selected && !is_structural(viewer_.selected) &&
      scene_.is_ancestor_or_self(kDistanceFieldId, viewer_.selected))
    req.add_adopt(viewer_.selected);
  connection_.call("", &Stub::AddNode, std::move(req),
                   [this](const grpc::Status& st, const v1::AddNodeResponse& r) {
                     edit_done("Add", st, r.revision());
                     if (!st.ok()) return;
                     notify("added " + r.node().name(), false);
                     select(r.id());
                   });
}

void Commands::move_node(uint32_t id, uint32_t new_parent, int index) {
  if (custom_shader_active_) {
    return topology_edit("Move", [this, id, new_parent, index] {
      custom_shader_active_ = false;
      move_node(id, new_parent, index);
    });
  }
  v1::MoveNodeRequest req;
  req.set_id(id);
  req.set_new_parent(new_parent);
  req.set_index(index);
  *req.mutable_origin() = origin(false);
  move_error_.clear();
  connection_.call("", &Stub::MoveNode, std::move(req),
                   [this](const grpc::Status& st, const v1::EditResponse& r) {
                     if (st.ok()) {
                       saw_scene_revision(r.revision());
                       return;
                     }
                     // A refused move is the user's rule violation, explained in the
                     // server's words (§5.4.3).
                     move_error_ = st.error_message().empty() ? describe_status(st) : st.error_message();
                     notify("Move refused: " + move_error_, true);
                   });
}

void Commands::rename_node(uint32_t id, const std::string& name) {
  v1::RenameNodeRequest req;
  req.set_id(id);
  req.set_name(name);
  *req.mutable_origin() = origin(false);
  connection_.call("", &Stub::RenameNode, std::move(req),
                   [this](const grpc::Status& st, const v1::EditResponse& r) {
                     edit_done("Rename", st, r.revision());
                   });
}

void Commands::set_param(uint32_t id, const std::string& name, const std::vector<float>& value,
                         bool interactive) {
  scene_.set_param_local(id, name, value);
  v1::SetParamsRequest req;
  req.set_id(id);
  v1::Param* p = req.add_params();
  p->set_name(name);
  for (float v : value) p->add_value(v);
  *req.mutable_origin() = origin(interactive);
  connection_.call("param:" + std::to_string(id) + ":" + name, &Stub::SetParams, std::move(req),
                   [this, name](const grpc::Status& st, const v1::EditResponse& r) {
                     edit_done(name, st, r.revision());
                   });
}

void Commands::set_render_setting(const std::string& name, const std::vector<float>& value,
                                  bool interactive) {
  v1::SetRenderSettingsRequest req;
  v1::Param* p = req.add_settings();
  p->set_name(name);
  for (float v : value) p->add_value(v);
  *req.mutable_origin() = origin(interactive);
  connection_.call("render:" + name, &Stub::SetRenderSettings, std::move(req),
                   [this, name](const grpc::Status& st, const v1::EditResponse& r) {
                     edit_done(name, st, r.revision());
                   });
}

void Commands::begin_group(const std::string& label) {
  v1::BeginGroupRequest req;
  req.set_label(label);
  *req.mutable_origin() = origin(true);
  connection_.call("", &Stub::BeginGroup, std::move(req),
                   [this](const grpc::Status& st, const v1::GroupResponse&) {
                     if (!st.ok()) notify("BeginGroup: " + describe_status(st), true);
                   });
}

void Commands::end_group() {
  v1::EndGroupRequest req;
  *req.mutable_origin() = origin(false);
  connection_.call("", &Stub::EndGroup, std::move(req),
                   [this](const grpc::Status& st, const v1::GroupResponse& r) {
                     if (st.ok()) saw_scene_revision(r.revision());
                     else notify("EndGroup: " + describe_status(st), true);
                   });
}

// ---------------------------------------------------------------------------------------

void Commands::add_material(
    int type, std::function<void(const grpc::Status&, const v1::AddNodeResponse&)> done) {
  if (custom_shader_active_) {
    return topology_edit("Add material", [this, type, done] {
      custom_shader_active_ = false;
      add_material(type, done);
    });
  }
  v1::AddNodeRequest req;
  req.set_kind_name("material");
  req.set_parent(0);  // Lighting, like a light
  req.set_index(-1);
  v1::Param* p = req.add_params();
  p->set_name("type");
  p->add_value(float(type));
  *req.mutable_origin() = origin(false);
  connection_.call("", &Stub::AddNode, std::move(req),
                   [this, done](const grpc::Status& st, const v1::AddNodeResponse& r) {
                     edit_done("Add material", st, r.revision());
                     if (st.ok()) notify("added " + r.node().name(), false);
                     done(st, r);
                   });
}

void Commands::add_image(
    const std::string& path, std::function<void(const grpc::Status&, const v1::AddNodeResponse&)> done) {
  if (custom_shader_active_) {
    return topology_edit("Load image", [this, path, done] {
      custom_shader_active_ = false;
      add_image(path, done);
    });
  }
  const v1::EditOrigin from = origin(false);
  // The file is read on the command thread: an image of a few MiB on a slow disk must not
  // stall the UI.
  connection_.submit("", [this, path, from, done](Stub& stub) {
    grpc::Status st;
    v1::AddNodeResponse resp;
    std::string data;
    if (FILE* f = std::fopen(path.c_str(), "rb")) {
      char buf[65536];
      for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) data.append(buf, n);
      const bool failed = std::ferror(f) != 0;
      std::fclose(f);
      if (failed) st = grpc::Status(Code::INVALID_ARGUMENT, "cannot read " + path);
    } else {
      st = grpc::Status(Code::INVALID_ARGUMENT, "cannot open " + path);
    }
    if (st.ok()) {
      v1::AddImageRequest req;
      // The asset and the material are named after the file, without folder and extension.
      std::string name = path.substr(path.find_last_of('/') + 1);
      if (const size_t dot = name.find_last_of('.'); dot != std::string::npos && dot > 0) name.resize(dot);
      req.set_name(name.substr(0, 128));
      req.set_data(std::move(data));
      *req.mutable_origin() = from;
      st = connection_.invoke(stub, &Stub::AddImage, req, &resp, std::chrono::milliseconds(60000));
    }
    connection_.post_ui([this, st, resp, done] {
      if (st.ok()) {
        saw_scene_revision(resp.revision());
        notify("added " + resp.node().name(), false);
      }
      done(st, resp);
    });
  });
}

void Commands::fetch_image(uint32_t asset_id, uint32_t max_size,
                           std::function<void(const grpc::Status&, const v1::ImageData&)> done) {
  v1::GetImageRequest req;
  req.set_asset_id(asset_id);
  req.set_max_size(max_size);
  connection_.call("", &Stub::GetImage, std::move(req), std::move(done));
}

void Commands::pick(glm::vec2 p, std::function<void(const grpc::Status&, const v1::PickResponse&)> done) {
  if (!viewer_.viewer_id) {
    done(grpc::Status(Code::UNAVAILABLE, "not connected"), v1::PickResponse());
    return;
  }
  v1::PickRequest req;
  req.set_viewer_id(viewer_.viewer_id);
  req.set_x(pixel(p.x));
  req.set_y(pixel(p.y));
  req.set_select(false);
  connection_.call("", &Stub::Pick, std::move(req), std::move(done));
}

std::vector<uint32_t> Commands::primitives_below(uint32_t id, const std::string& param) const {
  std::vector<uint32_t> out;
  std::vector<uint32_t> stack{id};
  // Bounded: a corrupt mirror (a cycle) must not hang the UI.
  for (size_t guard = 0; !stack.empty() && guard < 100000; ++guard) {
    const uint32_t at = stack.back();
    stack.pop_back();
    const v1::Node* n = scene_.find(at);
    if (!n) continue;
    if (scene_.param(at, param)) {
      out.push_back(at);
      continue;
    }
    for (int i = n->children_size() - 1; i >= 0; --i) stack.push_back(n->children(i));
  }
  return out;
}

int Commands::assign_material(uint32_t target, uint32_t material, const std::string& param) {
  // Only what lies in the distance field carries materials (not lights, not materials).
  if (!target || !scene_.is_ancestor_or_self(kDistanceFieldId, target)) return 0;
  const std::vector<uint32_t> objects = primitives_below(target, param);
  if (objects.empty()) return 0;
  const v1::Node* material_node = scene_.find(material);
  const v1::Node* target_node = scene_.find(target);
  const std::string label = (param == "material" ? "Assign " : "Displace with ") +
                            (material_node ? material_node->name() : std::to_string(material)) +
                            " to " + (target_node ? target_node->name() : std::to_string(target));
  // A group makes a transform's many primitives one undo step; one object needs none.
  if (objects.size() > 1) begin_group(label);
  for (uint32_t id : objects) set_param(id, param, {float(material)}, false);
  if (objects.size() > 1) end_group();
  return int(objects.size());
}

void Commands::sync(std::function<void()> done) {
  const uint32_t viewer = viewer_.viewer_id;
  connection_.submit("", [this, viewer, done](Stub& stub) {
    v1::GetViewerRequest req;
    req.set_viewer_id(viewer);
    v1::ViewerState state;
    const grpc::Status st = connection_.invoke(stub, &Stub::GetViewer, req, &state);
    v1::ServerInfo info;
    const grpc::Status st2 = connection_.invoke(stub, &Stub::GetServerInfo, v1::GetServerInfoRequest(), &info);
    connection_.post_ui([this, st, state, st2, info, done] {
      if (st.ok() && state.viewer_id() == viewer_.viewer_id) viewer_.take_server_state(state);
      if (st2.ok()) saw_scene_revision(info.scene_revision());
      done();
    });
  });
}

}  // namespace dfm::gui
