// proto <-> scene at the service boundary (CONVENTIONS.md §6): the only place that knows
// both the wire messages and the scene types. Conversions from the wire validate and
// return an INVALID_ARGUMENT Status with the reason; conversions to the wire cannot fail.
#pragma once

#include <grpcpp/support/status.h>

#include <string>
#include <vector>

#include "dfm.pb.h"
#include "rpc/scene_host.h"
#include "rpc/viewer_session.h"
#include "scene/camera.h"
#include "scene/graph.h"
#include "scene/manipulator.h"

namespace dfm::rpc {

grpc::Status to_grpc(const scene::Status& status);

void to_proto(const scene::Node& node, v1::Node* out);
void to_proto(const scene::SceneGraph& scene, v1::Scene* out);
void to_proto(const SceneEvent& event, v1::SceneEvent* out);
void to_proto(const ViewerState& state, v1::ViewerState* out);
void to_proto(const NamedCamera& camera, v1::Camera* out);
void catalogue_to_proto(v1::Catalogue* out);

scene::ParamList from_proto(const google::protobuf::RepeatedPtrField<v1::Param>& params);
// Validates: finite numbers, eye != target, fov in (0, 180), ortho height > 0; unset
// fields take the documented defaults.
scene::Result<NamedCamera> from_proto(const v1::Camera& camera);
scene::Result<ViewerQuality> from_proto(const v1::ViewerQuality& quality);
// A viewer's camera list (OpenViewer, UpdateViewer): at most 16, each as above.
scene::Result<std::vector<NamedCamera>> cameras_from_proto(
    const google::protobuf::RepeatedPtrField<v1::Camera>& cameras);
// An image or viewer size: both sides in [1, kMaxImageSide]; `what` names it in the error.
scene::Status check_image_size(uint32_t width, uint32_t height, const char* what);
// ViewerOverlays into `state` (grid, axes, manipulators, slice plane): all of them, or
// none and the reason when the slice plane is invalid.
scene::Status overlays_from_proto(const v1::ViewerOverlays& overlays, ViewerState* state);

// dfm.proto's enums, each converted here and nowhere else. From the wire the value is an
// int (proto3 keeps unknown numbers): one that names no enumerator is INVALID_ARGUMENT,
// naming the field. Towards the wire the conversion cannot fail.
scene::Result<Layout> layout_from_proto(int layout);
scene::Result<Encoding> encoding_from_proto(int encoding);
scene::Result<ViewerMode> viewer_mode_from_proto(int mode);
scene::Result<render::ViewMode> view_mode_from_proto(int mode);
// ViewerState.view_modes: at most 4 entries, each a known ViewMode.
scene::Result<std::vector<render::ViewMode>> view_modes_from_proto(
    const google::protobuf::RepeatedField<int>& modes);
scene::Result<scene::Handle> handle_from_proto(int handle);
v1::Layout to_proto(Layout layout);
v1::Encoding to_proto(Encoding encoding);
v1::ViewerMode to_proto(ViewerMode mode);
v1::ViewMode to_proto(render::ViewMode mode);
v1::ManipulatorHandle to_proto(scene::Handle handle);
EditOrigin from_proto(const v1::EditOrigin& origin);
// A slice plane (Slice, ViewerOverlays.slice_plane), validated; `samples`: check and keep
// width and height (the Slice call), else they are ignored.
scene::Result<scene::SliceSpec> slice_from_proto(const v1::SliceRequest& req, bool samples);
void to_proto(const scene::SliceSpec& spec, v1::SliceRequest* out);

// A distance query's points (DistanceRequest, either form), validated: one form only,
// whole points, at most `max_points`, every coordinate finite. The packed form's bytes are
// little-endian float32 whatever the host's byte order.
scene::Result<std::vector<glm::vec3>> distance_points_from_proto(const v1::DistanceRequest& req,
                                                                 size_t max_points);
// Whether the reply to `req` uses the packed (bytes) fields.
inline bool distance_reply_packed(const v1::DistanceRequest& req) {
  return !req.points_f32().empty();
}
// Writes `count` 32-bit words (float or uint32) into `out` as little-endian bytes.
void words_to_le_bytes(const void* words, size_t count, std::string* out);

}  // namespace dfm::rpc
