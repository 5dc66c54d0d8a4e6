#include "rpc/proto_convert.h"

#include <cmath>
#include <cstring>

namespace dfm::rpc {

using scene::Result;
using scene::Status;

grpc::Status to_grpc(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  switch (status.code()) {
    case scene::ErrorCode::kInvalidArgument:
      return {grpc::StatusCode::INVALID_ARGUMENT, status.message()};
    case scene::ErrorCode::kNotFound:
      return {grpc::StatusCode::NOT_FOUND, status.message()};
    case scene::ErrorCode::kFailedPrecondition:
      return {grpc::StatusCode::FAILED_PRECONDITION, status.message()};
  }
  return {grpc::StatusCode::INTERNAL, status.message()};
}

void to_proto(const scene::Node& node, v1::Node* out) {
  const scene::KindSpec& spec = scene::kind_spec(node.kind);
  out->set_id(node.id);
  out->set_kind(v1::NodeKind(int(node.kind)));
  out->set_kind_name(spec.name);
  out->set_name(node.name);
  out->set_parent(node.parent);
  for (scene::NodeId c : node.children) out->add_children(c);
  for (size_t i = 0; i < spec.params.size(); ++i) {
    v1::Param* p = out->add_params();
    p->set_name(spec.params[i].name);
    const size_t offset = scene::value_offset(spec, int(i));
    const int n = scene::component_count(spec.params[i].type);
    for (int k = 0; k < n; ++k) p->add_value(node.values[offset + size_t(k)]);
  }
}

void to_proto(const scene::SceneGraph& scene, v1::Scene* out) {
  out->set_revision(scene.revision());
  out->set_topology_revision(scene.topology_revision());
  std::vector<scene::NodeId> stack{scene::kRootId};  // pre-order: parents first
  while (!stack.empty()) {
    const scene::Node& n = scene.node(stack.back());
    stack.pop_back();
    to_proto(n, out->add_nodes());
    for (auto it = n.children.rbegin(); it != n.children.rend(); ++it) stack.push_back(*it);
  }
  const auto& specs = scene::render_setting_specs();
  const std::vector<float>& values = scene.render_values();
  for (size_t i = 0; i < specs.size() && i < values.size(); ++i) {
    v1::Param* p = out->add_render_settings();
    p->set_name(specs[i].name);
    p->add_value(values[i]);
  }
  for (const auto& [id, a] : scene.assets()) {
    v1::AssetInfo* info = out->add_assets();
    info->set_id(id);
    info->set_kind(scene::asset_kind_name(a.kind));
    info->set_name(a.name);
    info->set_byte_size(a.byte_size());
    if (a.grid) {
      info->set_width(uint32_t(a.grid->size.x));
      info->set_height(uint32_t(a.grid->size.y));
      info->set_depth(uint32_t(a.grid->size.z));
    } else {
      info->set_width(uint32_t(a.width));
      info->set_height(uint32_t(a.height));
      info->set_format(a.format);
    }
  }
}

void to_proto(const SceneEvent& e, v1::SceneEvent* out) {
  using K = SceneEvent::Kind;
  v1::SceneEvent::Kind kind = v1::SceneEvent::KIND_UNSPECIFIED;
  switch (e.kind) {
    case K::kSnapshot: kind = v1::SceneEvent::SNAPSHOT; break;
    case K::kNodeAdded: kind = v1::SceneEvent::NODE_ADDED; break;
    case K::kNodeDeleted: kind = v1::SceneEvent::NODE_DELETED; break;
    case K::kParamsChanged: kind = v1::SceneEvent::PARAMS_CHANGED; break;
    case K::kNodeRenamed: kind = v1::SceneEvent::NODE_RENAMED; break;
    case K::kNodeMoved: kind = v1::SceneEvent::NODE_MOVED; break;
    case K::kRenderSettingsChanged: kind = v1::SceneEvent::RENDER_SETTINGS_CHANGED; break;
    case K::kSceneReplaced: kind = v1::SceneEvent::SCENE_REPLACED; break;
    case K::kCompileFailed: kind = v1::SceneEvent::COMPILE_FAILED; break;
    case K::kShaderChanged: kind = v1::SceneEvent::SHADER_CHANGED; break;
  }
  out->set_kind(kind);
  out->set_revision(e.revision);
  for (const scene::Node& n : e.nodes) to_proto(n, out->add_nodes());
  for (scene::NodeId id : e.removed) out->add_removed_ids(id);
  if (e.scene) {
    if (e.kind == K::kRenderSettingsChanged) {
      v1::Scene full;
      to_proto(*e.scene, &full);
      *out->mutable_scene()->mutable_render_settings() = full.render_settings();
      out->mutable_scene()->set_revision(full.revision());
      out->mutable_scene()->set_topology_revision(full.topology_revision());
    } else {
      to_proto(*e.scene, out->mutable_scene());
    }
  }
  out->set_label(e.label);
  out->set_origin_viewer(e.origin_viewer);
  out->set_message(e.message);
}

static void vec_to_proto(glm::vec3 v, v1::Vec3* out) {
  out->set_x(v.x);
  out->set_y(v.y);
  out->set_z(v.z);
}

void to_proto(const NamedCamera& c, v1::Camera* out) {
  out->set_name(c.name);
  vec_to_proto(c.camera.eye, out->mutable_eye());
  vec_to_proto(c.camera.target, out->mutable_target());
  vec_to_proto(c.camera.up, out->mutable_up());
  out->set_fov_y(c.camera.fov_y_degrees);
  out->set_projection(c.camera.projection == scene::Projection::kOrthographic
                          ? v1::Camera::ORTHOGRAPHIC
                          : v1::Camera::PERSPECTIVE);
  out->set_ortho_height(c.camera.ortho_height);
}

void to_proto(const ViewerState& s, v1::ViewerState* out) {
  out->set_viewer_id(s.id);
  out->set_width(uint32_t(s.width));
  out->set_height(uint32_t(s.height));
  out->set_layout(to_proto(s.layout));
  for (const NamedCamera& c : s.cameras) to_proto(c, out->add_cameras());
  out->set_mode(to_proto(s.mode));
  out->set_selected(s.selected);
  v1::ViewerQuality* q = out->mutable_quality();
  q->set_encoding(to_proto(s.quality.encoding));
  q->set_jpeg_quality(s.quality.jpeg_quality);
  q->set_subsample_while_interacting(s.quality.subsample_while_interacting);
  q->set_interactive_scale(s.quality.interactive_scale);
  q->set_interactive_jpeg_quality(s.quality.interactive_jpeg_quality);
  q->set_refine_delay_ms(s.quality.refine_delay_ms);
  q->set_supersample(s.quality.supersample);
  out->set_state_revision(s.state_revision);
  out->set_client_name(s.client_name);
  out->mutable_overlays()->set_hide_grid(s.hide_grid);
  out->mutable_overlays()->set_hide_axes(s.hide_axes);
  out->mutable_overlays()->set_hide_manipulators(s.hide_manipulators);
  out->mutable_overlays()->set_show_slice_plane(s.show_slice);
  if (s.show_slice) to_proto(s.slice, out->mutable_overlays()->mutable_slice_plane());
  out->set_hovered(to_proto(s.hovered));
  out->set_active(to_proto(s.active));
  out->set_split_x(s.split_x);
  out->set_split_y(s.split_y);
  for (render::ViewMode m : s.view_modes) out->add_view_modes(to_proto(m));
}

void catalogue_to_proto(v1::Catalogue* out) {
  auto param = [](const scene::ParamSpec& p, v1::ParamSpec* o) {
    o->set_name(p.name);
    o->set_type(scene::param_type_name(p.type));
    for (int k = 0; k < scene::component_count(p.type); ++k) o->add_default_value(p.value[size_t(k)]);
    o->set_min(p.min);
    o->set_max(p.max);
    o->set_doc(p.doc);
    o->set_display_name(p.display_name ? p.display_name : p.name);
  };
  for (const scene::KindSpec& k : scene::catalogue()) {
    v1::KindSpec* o = out->add_kinds();
    o->set_kind(v1::NodeKind(int(k.kind)));
    o->set_name(k.name);
    o->set_display_name(k.display_name);
    o->set_category(v1::NodeCategory(int(k.category) + 1));
    for (const scene::ParamSpec& p : k.params) param(p, o->add_params());
    o->set_min_children(k.min_children);
    o->set_max_children(k.max_children);
    o->set_exact(k.exactness == scene::Exactness::kExact);
    o->set_exact_param(k.exact_param ? k.exact_param : "");
    o->set_lipschitz(k.lipschitz);
    o->set_equation(k.equation ? k.equation : "");
  }
  for (const scene::ParamSpec& p : scene::render_setting_specs()) param(p, out->add_render_settings());
}

scene::ParamList from_proto(const google::protobuf::RepeatedPtrField<v1::Param>& params) {
  scene::ParamList out;
  out.reserve(size_t(params.size()));
  for (const v1::Param& p : params) out.push_back({p.name(), {p.value().begin(), p.value().end()}});
  return out;
}

static bool finite(const v1::Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

Result<NamedCamera> from_proto(const v1::Camera& c) {
  NamedCamera out;
  out.name = c.name();
  if (out.name.size() > 128) return Status::invalid("camera name is longer than 128 bytes");
  if (!finite(c.eye()) || !finite(c.target()) || !finite(c.up()) || !std::isfinite(c.fov_y()) ||
      !std::isfinite(c.ortho_height())) {
    return Status::invalid("camera '" + out.name + "' has a non-finite number");
  }
  out.camera.eye = {c.eye().x(), c.eye().y(), c.eye().z()};
  out.camera.target = {c.target().x(), c.target().y(), c.target().z()};
  if (c.has_up() && (c.up().x() != 0 || c.up().y() != 0 || c.up().z() != 0)) {
    out.camera.up = {c.up().x(), c.up().y(), c.up().z()};
  }
  if (glm::length(out.camera.target - out.camera.eye) < 1e-6f) {
    return Status::invalid("camera '" + out.name + "': eye and target coincide");
  }
  if (std::abs(glm::dot(glm::normalize(out.camera.up),
                        glm::normalize(out.camera.target - out.camera.eye))) > 0.9999f) {
    return Status::invalid("camera '" + out.name + "': up is parallel to the view direction");
  }
  out.camera.fov_y_degrees = c.fov_y() == 0.0f ? 45.0f : c.fov_y();
  if (out.camera.fov_y_degrees < 1.0f || out.camera.fov_y_degrees > 179.0f) {
    return Status::invalid("camera fov_y must be in [1, 179] degrees, got " +
                           std::to_string(c.fov_y()));
  }
  if (c.projection() != v1::Camera::PERSPECTIVE && c.projection() != v1::Camera::ORTHOGRAPHIC) {
    return Status::invalid("unknown camera projection " + std::to_string(int(c.projection())));
  }
  out.camera.projection = c.projection() == v1::Camera::ORTHOGRAPHIC
                              ? scene::Projection::kOrthographic
                              : scene::Projection::kPerspective;
  out.camera.ortho_height = c.ortho_height() == 0.0f ? 6.0f : c.ortho_height();
  if (out.camera.ortho_height <= 0.0f || out.camera.ortho_height > 1e5f) {
    return Status::invalid("camera ortho_height must be in (0, 100000]");
  }
  return out;
}

Result<ViewerQuality> from_proto(const v1::ViewerQuality& q) {
  ViewerQuality out;
  Result<Encoding> enc = encoding_from_proto(q.encoding());
  if (!enc.ok()) return enc.status();
  out.encoding = enc.value();
  auto quality = [](int v, int fallback, const char* name, int* dst) -> Status {
    if (v == 0) v = fallback;
    if (v < 1 || v > 100) {
      return Status::invalid(std::string(name) + " must be in [1, 100], got " + std::to_string(v));
    }
    *dst = v;
    return {};
  };
  if (Status s = quality(q.jpeg_quality(), 90, "jpeg_quality", &out.jpeg_quality); !s.ok()) return s;
  if (Status s = quality(q.interactive_jpeg_quality(), 60, "interactive_jpeg_quality",
                         &out.interactive_jpeg_quality);
      !s.ok()) {
    return s;
  }
  out.subsample_while_interacting = q.subsample_while_interacting();
  out.interactive_scale = q.interactive_scale() == 0.0f ? 0.5f : q.interactive_scale();
  if (!(out.interactive_scale > 0.0f && out.interactive_scale <= 1.0f)) {
    return Status::invalid("interactive_scale must be in (0, 1]");
  }
  out.refine_delay_ms = q.refine_delay_ms() == 0 ? 150 : q.refine_delay_ms();
  if (out.refine_delay_ms < 1 || out.refine_delay_ms > 10000) {
    return Status::invalid("refine_delay_ms must be in [1, 10000]");
  }
  out.supersample = q.supersample() == 0 ? 1 : q.supersample();
  if (out.supersample != 1 && out.supersample != 2) {
    return Status::invalid("supersample must be 1 (off) or 2 (2x2), got " +
                           std::to_string(q.supersample()));
  }
  return out;
}

Result<std::vector<NamedCamera>> cameras_from_proto(
    const google::protobuf::RepeatedPtrField<v1::Camera>& cameras) {
  if (cameras.size() > 16) return Status::invalid("a viewer holds at most 16 cameras");
  std::vector<NamedCamera> out;
  for (const v1::Camera& c : cameras) {
    Result<NamedCamera> cam = from_proto(c);
    if (!cam.ok()) return cam.status();
    out.push_back(cam.value());
  }
  return out;
}

Status check_image_size(uint32_t width, uint32_t height, const char* what) {
  if (width < 1 || height < 1 || width > uint32_t(kMaxImageSide) ||
      height > uint32_t(kMaxImageSide)) {
    return Status::invalid(std::string(what) + " size " + std::to_string(width) + "x" +
                           std::to_string(height) + " is outside [1, " +
                           std::to_string(kMaxImageSide) + "]");
  }
  return {};
}

Status overlays_from_proto(const v1::ViewerOverlays& o, ViewerState* state) {
  scene::SliceSpec slice = state->slice;
  if (o.show_slice_plane()) {
    Result<scene::SliceSpec> parsed = slice_from_proto(o.slice_plane(), false);
    if (!parsed.ok()) return parsed.status();
    slice = parsed.value();
  }
  state->hide_grid = o.hide_grid();
  state->hide_axes = o.hide_axes();
  state->hide_manipulators = o.hide_manipulators();
  state->show_slice = o.show_slice_plane();
  state->slice = slice;
  return {};
}

namespace {

// One table per enum, read both ways, so the two directions cannot disagree.
template <typename Ours, typename Wire>
struct EnumPair {
  Ours ours;
  Wire wire;
};

constexpr EnumPair<Layout, v1::Layout> kLayouts[] = {
    {Layout::kSingle, v1::LAYOUT_SINGLE},
    {Layout::kDual, v1::LAYOUT_DUAL},
    {Layout::kQuad, v1::LAYOUT_QUAD},
};
constexpr EnumPair<Encoding, v1::Encoding> kEncodings[] = {
    {Encoding::kJpeg, v1::ENCODING_JPEG},
    {Encoding::kPng, v1::ENCODING_PNG},
    {Encoding::kRawRgb, v1::ENCODING_RAW_RGB},
};
constexpr EnumPair<ViewerMode, v1::ViewerMode> kViewerModes[] = {
    {ViewerMode::kCamera, v1::MODE_CAMERA},       {ViewerMode::kSelect, v1::MODE_SELECT},
    {ViewerMode::kTranslate, v1::MODE_TRANSLATE}, {ViewerMode::kRotate, v1::MODE_ROTATE},
    {ViewerMode::kScale, v1::MODE_SCALE},
};
constexpr EnumPair<render::ViewMode, v1::ViewMode> kViewModes[] = {
    {render::ViewMode::kShaded, v1::VIEW_SHADED},
    {render::ViewMode::kWorkImage, v1::VIEW_WORK_IMAGE},
    {render::ViewMode::kShadowsAndAo, v1::VIEW_SHADOWS_AO},
};
using scene::Handle;
constexpr EnumPair<Handle, v1::ManipulatorHandle> kHandles[] = {
    {Handle::kNone, v1::HANDLE_NONE},
    {Handle::kTranslateX, v1::HANDLE_TRANSLATE_X},
    {Handle::kTranslateY, v1::HANDLE_TRANSLATE_Y},
    {Handle::kTranslateZ, v1::HANDLE_TRANSLATE_Z},
    {Handle::kRotateX, v1::HANDLE_ROTATE_X},
    {Handle::kRotateY, v1::HANDLE_ROTATE_Y},
    {Handle::kRotateZ, v1::HANDLE_ROTATE_Z},
    {Handle::kScaleX, v1::HANDLE_SCALE_X},
    {Handle::kScaleY, v1::HANDLE_SCALE_Y},
    {Handle::kScaleZ, v1::HANDLE_SCALE_Z},
    {Handle::kScaleUniform, v1::HANDLE_SCALE_UNIFORM},
};

template <typename Ours, typename Wire, size_t N>
Result<Ours> from_wire(const EnumPair<Ours, Wire> (&table)[N], int value, const char* what,
                       const char* names) {
  for (const auto& e : table) {
    if (int(e.wire) == value) return e.ours;
  }
  return Status::invalid("unknown " + std::string(what) + " " + std::to_string(value) + " (" +
                         names + ")");
}

template <typename Ours, typename Wire, size_t N>
Wire to_wire(const EnumPair<Ours, Wire> (&table)[N], Ours value) {
  for (const auto& e : table) {
    if (e.ours == value) return e.wire;
  }
  return table[0].wire;  // unreachable: every table lists every enumerator of ours
}

}  // namespace

Result<Layout> layout_from_proto(int layout) {
  return from_wire(kLayouts, layout, "layout", "LAYOUT_SINGLE, LAYOUT_DUAL or LAYOUT_QUAD");
}

Result<Encoding> encoding_from_proto(int encoding) {
  return from_wire(kEncodings, encoding, "encoding",
                   "ENCODING_JPEG, ENCODING_PNG or ENCODING_RAW_RGB");
}

Result<ViewerMode> viewer_mode_from_proto(int mode) {
  return from_wire(kViewerModes, mode, "viewer mode",
                   "MODE_CAMERA, MODE_SELECT, MODE_TRANSLATE, MODE_ROTATE or MODE_SCALE");
}

Result<render::ViewMode> view_mode_from_proto(int mode) {
  return from_wire(kViewModes, mode, "view mode",
                   "VIEW_SHADED, VIEW_WORK_IMAGE or VIEW_SHADOWS_AO");
}

Result<std::vector<render::ViewMode>> view_modes_from_proto(
    const google::protobuf::RepeatedField<int>& modes) {
  if (modes.size() > 4) {
    return Status::invalid("view_modes has " + std::to_string(modes.size()) +
                           " entries; a layout has at most 4 cells");
  }
  std::vector<render::ViewMode> out;
  for (int m : modes) {
    Result<render::ViewMode> mode = view_mode_from_proto(m);
    if (!mode.ok()) return mode.status();
    out.push_back(mode.value());
  }
  return out;
}

Result<Handle> handle_from_proto(int handle) {
  return from_wire(kHandles, handle, "manipulator handle", "HANDLE_NONE to HANDLE_SCALE_UNIFORM");
}

v1::Layout to_proto(Layout layout) { return to_wire(kLayouts, layout); }
v1::Encoding to_proto(Encoding encoding) { return to_wire(kEncodings, encoding); }
v1::ViewerMode to_proto(ViewerMode mode) { return to_wire(kViewerModes, mode); }
v1::ViewMode to_proto(render::ViewMode mode) { return to_wire(kViewModes, mode); }
v1::ManipulatorHandle to_proto(Handle handle) { return to_wire(kHandles, handle); }

EditOrigin from_proto(const v1::EditOrigin& origin) {
  return {origin.viewer_id(), origin.interactive()};
}

Result<scene::SliceSpec> slice_from_proto(const v1::SliceRequest& req, bool samples) {
  scene::SliceSpec spec;
  auto vec = [](const v1::Vec3& v) { return glm::vec3(v.x(), v.y(), v.z()); };
  spec.origin = vec(req.origin());
  spec.u = vec(req.u());
  spec.v = vec(req.v());
  spec.contour_spacing = req.contour_spacing() == 0.0f ? 0.25f : req.contour_spacing();
  spec.range = req.range() == 0.0f ? 2.0f : req.range();
  for (glm::vec3 p : {spec.origin, spec.u, spec.v}) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      return Status::invalid("the slice has a non-finite coordinate");
    }
  }
  if (!(glm::length(glm::cross(spec.u, spec.v)) >= 1e-8f)) {
    return Status::invalid("the slice's u and v must be non-zero and not parallel");
  }
  if (samples) {
    constexpr uint64_t kMaxSamples = 1u << 20;
    if (req.width() < 1 || req.height() < 1 || req.width() > 4096 || req.height() > 4096 ||
        uint64_t(req.width()) * req.height() > kMaxSamples) {
      return Status::invalid("a slice has 1..4096 samples a side and at most " +
                             std::to_string(kMaxSamples) + " in all");
    }
    spec.width = int(req.width());
    spec.height = int(req.height());
  } else {
    spec.width = spec.height = scene::kSliceOverlaySamples;
  }
  if (!(spec.contour_spacing > 0.0f) || !std::isfinite(spec.contour_spacing) ||
      !(spec.range > 0.0f) || !std::isfinite(spec.range)) {
    return Status::invalid("contour_spacing and range must be positive");
  }
  switch (req.transfer()) {
    case v1::SliceRequest::TRANSFER_NONE: spec.transfer = scene::SliceTransfer::kNone; break;
    case v1::SliceRequest::ISOCONTOURS: spec.transfer = scene::SliceTransfer::kIsocontours; break;
    case v1::SliceRequest::INSIDE_OUTSIDE: spec.transfer = scene::SliceTransfer::kInsideOutside; break;
    case v1::SliceRequest::STEPPED: spec.transfer = scene::SliceTransfer::kStepped; break;
    default:
      return Status::invalid("unknown transfer function " + std::to_string(int(req.transfer())));
  }
  return spec;
}

void to_proto(const scene::SliceSpec& spec, v1::SliceRequest* out) {
  auto vec = [](glm::vec3 p, v1::Vec3* o) {
    o->set_x(p.x);
    o->set_y(p.y);
    o->set_z(p.z);
  };
  vec(spec.origin, out->mutable_origin());
  vec(spec.u, out->mutable_u());
  vec(spec.v, out->mutable_v());
  out->set_contour_spacing(spec.contour_spacing);
  out->set_range(spec.range);
  switch (spec.transfer) {
    case scene::SliceTransfer::kNone: out->set_transfer(v1::SliceRequest::TRANSFER_NONE); break;
    case scene::SliceTransfer::kIsocontours: out->set_transfer(v1::SliceRequest::ISOCONTOURS); break;
    case scene::SliceTransfer::kInsideOutside: out->set_transfer(v1::SliceRequest::INSIDE_OUTSIDE); break;
    case scene::SliceTransfer::kStepped: out->set_transfer(v1::SliceRequest::STEPPED); break;
  }
}

namespace {

static_assert(sizeof(glm::vec3) == 3 * sizeof(float), "points are copied as packed floats");
static_assert(sizeof(float) == sizeof(uint32_t), "float32 travels as 32-bit words");

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
constexpr bool kBigEndianHost = true;
#else
constexpr bool kBigEndianHost = false;
#endif

// Copies `count` 32-bit words between native and little-endian byte order (the same
// operation both ways): a plain copy on little-endian hosts.
void copy_le_words(void* dst, const void* src, size_t count) {
  std::memcpy(dst, src, count * 4);
  if constexpr (kBigEndianHost) {
    auto* b = static_cast<unsigned char*>(dst);
    for (size_t i = 0; i < count; ++i, b += 4) {
      std::swap(b[0], b[3]);
      std::swap(b[1], b[2]);
    }
  }
}

// The index of the first NaN or infinite number of v[0, count), or count. A branch-free
// pass over the exponent bits first (it vectorizes: every query pays it); the search for
// the index only runs for a request that is refused.
size_t first_non_finite(const float* v, size_t count) {
  uint32_t any = 0;
  for (size_t i = 0; i < count; ++i) {
    uint32_t bits;
    std::memcpy(&bits, v + i, sizeof bits);
    any |= uint32_t((bits & 0x7f800000u) == 0x7f800000u);
  }
  if (!any) return count;
  for (size_t i = 0; i < count; ++i) {
    if (!std::isfinite(v[i])) return i;
  }
  return count;
}

}  // namespace

Result<std::vector<glm::vec3>> distance_points_from_proto(const v1::DistanceRequest& req,
                                                          size_t max_points) {
  const std::string& packed = req.points_f32();
  if (!packed.empty() && req.points_size() != 0) {
    return Status::invalid("a distance query holds points or points_f32, not both");
  }
  size_t n = 0;
  if (!packed.empty()) {
    if (packed.size() % 12 != 0) {
      return Status::invalid("points_f32 must hold 12 bytes (x, y, z as little-endian float32) "
                             "per point; got " + std::to_string(packed.size()) +
                             " bytes, not a multiple of 12");
    }
    n = packed.size() / 12;
  } else {
    if (req.points_size() % 3 != 0) {
      return Status::invalid("points must hold x y z triples; got " +
                             std::to_string(req.points_size()) + " numbers");
    }
    n = size_t(req.points_size()) / 3;
  }
  if (n > max_points) {
    return Status::invalid("at most " + std::to_string(max_points) + " points per query; got " +
                           std::to_string(n) + " (split larger queries into several requests)");
  }
  std::vector<glm::vec3> points(n);
  if (n == 0) return Result<std::vector<glm::vec3>>(std::move(points));
  float* coords = &points[0].x;  // n x 3 contiguous floats (static_assert above)
  if (!packed.empty()) {
    copy_le_words(coords, packed.data(), 3 * n);
  } else {
    std::memcpy(coords, req.points().data(), 3 * n * sizeof(float));
  }
  const size_t bad = first_non_finite(coords, 3 * n);
  if (bad != 3 * n) {
    return Status::invalid("point " + std::to_string(bad / 3) +
                           " has a non-finite coordinate (NaN or infinity); distance queries "
                           "take finite points only");
  }
  return Result<std::vector<glm::vec3>>(std::move(points));
}

void words_to_le_bytes(const void* words, size_t count, std::string* out) {
  out->resize(count * 4);
  if (count) copy_le_words(&(*out)[0], words, count);
}

}  // namespace dfm::rpc
