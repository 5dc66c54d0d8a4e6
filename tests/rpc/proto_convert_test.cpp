// The proto is one more expansion of the node catalogue: its enum must agree with
// node_kinds.def, and conversions validate what comes off the wire.
#include "rpc/proto_convert.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <set>

#include "scene/demo_scene.h"

namespace dfm::rpc {
namespace {

std::string upper(std::string s) {
  for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

TEST(ProtoConvertTest, ProtoNodeKindsAgreeWithTheCatalogue) {
  const google::protobuf::EnumDescriptor* e = v1::NodeKind_descriptor();
  size_t named = 0;
  for (const scene::KindSpec& k : scene::catalogue()) {
    const google::protobuf::EnumValueDescriptor* v = e->FindValueByNumber(int(k.kind));
    ASSERT_NE(v, nullptr) << k.name << " (" << int(k.kind) << ") is missing from dfm.proto";
    EXPECT_EQ(v->name(), "NODE_KIND_" + upper(k.name));
    ++named;
  }
  EXPECT_EQ(size_t(e->value_count()), named + 1) << "dfm.proto has kinds the catalogue lacks";
}

TEST(ProtoConvertTest, NodeCarriesEveryParameterInCatalogueOrder) {
  const scene::SceneGraph g = scene::make_demo_scene();
  for (const auto& [id, node] : g.nodes()) {
    v1::Node p;
    to_proto(node, &p);
    const scene::KindSpec& spec = scene::kind_spec(node.kind);
    ASSERT_EQ(size_t(p.params_size()), spec.params.size());
    size_t offset = 0;
    for (int i = 0; i < p.params_size(); ++i) {
      EXPECT_EQ(p.params(i).name(), spec.params[size_t(i)].name);
      for (float v : p.params(i).value()) EXPECT_EQ(v, node.values[offset++]);
    }
    EXPECT_EQ(offset, node.values.size());
  }
}

TEST(ProtoConvertTest, SceneIsPreOrderWithParentsFirst) {
  const scene::SceneGraph g = scene::make_demo_scene();
  v1::Scene s;
  to_proto(g, &s);
  ASSERT_EQ(size_t(s.nodes_size()), g.nodes().size());
  EXPECT_EQ(s.nodes(0).id(), scene::kRootId);
  std::set<uint32_t> seen;
  for (const v1::Node& n : s.nodes()) {
    if (n.id() != scene::kRootId) {
      EXPECT_TRUE(seen.count(n.parent())) << n.name();
    }
    seen.insert(n.id());
  }
}

TEST(ProtoConvertTest, CameraValidation) {
  v1::Camera c;
  c.mutable_eye()->set_z(5);
  auto ok = from_proto(c);
  ASSERT_TRUE(ok.ok());
  EXPECT_FLOAT_EQ(ok.value().camera.fov_y_degrees, 45.0f);  // unset: the default
  EXPECT_EQ(ok.value().camera.up, glm::vec3(0, 1, 0));

  v1::Camera same = c;
  same.mutable_target()->set_z(5);
  EXPECT_FALSE(from_proto(same).ok());  // eye == target
  v1::Camera nan = c;
  nan.mutable_eye()->set_x(std::nanf(""));
  EXPECT_FALSE(from_proto(nan).ok());
  v1::Camera wide = c;
  wide.set_fov_y(200);
  EXPECT_FALSE(from_proto(wide).ok());
  v1::Camera parallel = c;
  parallel.mutable_up()->set_z(1);
  EXPECT_FALSE(from_proto(parallel).ok());  // up along the view direction
}

TEST(ProtoConvertTest, QualityDefaultsAndRanges) {
  auto q = from_proto(v1::ViewerQuality());
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q.value().jpeg_quality, 90);
  EXPECT_FLOAT_EQ(q.value().interactive_scale, 0.5f);
  v1::ViewerQuality bad;
  bad.set_jpeg_quality(101);
  EXPECT_FALSE(from_proto(bad).ok());
  bad = v1::ViewerQuality();
  bad.set_interactive_scale(1.5f);
  EXPECT_FALSE(from_proto(bad).ok());
  EXPECT_FALSE(encoding_from_proto(17).ok());
  EXPECT_FALSE(layout_from_proto(-1).ok());
}

// Every enumerator of each wire enum converts to one of ours and back to itself, and each
// of ours goes out as a wire value that converts back to it: the two directions are one
// table, so they cannot disagree.
template <typename Ours, typename FromWire>
void expect_round_trip(const google::protobuf::EnumDescriptor* e, FromWire from_wire,
                       size_t ours_count) {
  std::set<int> seen;
  for (int i = 0; i < e->value_count(); ++i) {
    const int wire = e->value(i)->number();
    scene::Result<Ours> ours = from_wire(wire);
    ASSERT_TRUE(ours.ok()) << e->value(i)->name() << ": " << ours.status().message();
    EXPECT_EQ(int(to_proto(ours.value())), wire) << e->value(i)->name();
    seen.insert(int(ours.value()));
  }
  EXPECT_EQ(seen.size(), ours_count) << e->name() << " and ours differ in size";
  for (size_t i = 0; i < ours_count; ++i) {
    const Ours o = Ours(i);
    scene::Result<Ours> back = from_wire(int(to_proto(o)));
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(back.value(), o);
  }
}

TEST(ProtoConvertTest, EnumsConvertBothWaysThroughOneTable) {
  expect_round_trip<Layout>(v1::Layout_descriptor(), layout_from_proto, 3);
  expect_round_trip<Encoding>(v1::Encoding_descriptor(), encoding_from_proto, 3);
  expect_round_trip<ViewerMode>(v1::ViewerMode_descriptor(), viewer_mode_from_proto, 5);
  expect_round_trip<render::ViewMode>(v1::ViewMode_descriptor(), view_mode_from_proto, 3);
  expect_round_trip<scene::Handle>(v1::ManipulatorHandle_descriptor(), handle_from_proto, 11);
  // By name, not by number: the work image is the work image.
  EXPECT_EQ(view_mode_from_proto(v1::VIEW_WORK_IMAGE).value(), render::ViewMode::kWorkImage);
  EXPECT_EQ(view_mode_from_proto(v1::VIEW_SHADOWS_AO).value(), render::ViewMode::kShadowsAndAo);
  EXPECT_EQ(viewer_mode_from_proto(v1::MODE_ROTATE).value(), ViewerMode::kRotate);
  EXPECT_EQ(handle_from_proto(v1::HANDLE_SCALE_UNIFORM).value(), scene::Handle::kScaleUniform);
}

TEST(ProtoConvertTest, UnknownEnumValuesFromTheWireAreRefusedByName) {
  auto refusal = [](const scene::Status& st) {
    EXPECT_EQ(st.code(), scene::ErrorCode::kInvalidArgument);
    return st.message();
  };
  EXPECT_NE(refusal(view_mode_from_proto(3).status()).find("unknown view mode 3"), std::string::npos);
  EXPECT_NE(refusal(view_mode_from_proto(-1).status()).find("view mode -1"), std::string::npos);
  EXPECT_NE(refusal(viewer_mode_from_proto(5).status()).find("unknown viewer mode 5"), std::string::npos);
  EXPECT_NE(refusal(layout_from_proto(3).status()).find("unknown layout 3"), std::string::npos);
  EXPECT_NE(refusal(encoding_from_proto(17).status()).find("unknown encoding 17"), std::string::npos);
  EXPECT_NE(refusal(handle_from_proto(11).status()).find("manipulator handle 11"), std::string::npos);
  EXPECT_FALSE(handle_from_proto(-2).ok());

  google::protobuf::RepeatedField<int> modes;
  modes.Add(v1::VIEW_SHADED);
  modes.Add(1000);  // an unknown number after a good one
  EXPECT_NE(refusal(view_modes_from_proto(modes).status()).find("1000"), std::string::npos);
  modes.Clear();
  for (int i = 0; i < 5; ++i) modes.Add(v1::VIEW_SHADED);
  EXPECT_NE(refusal(view_modes_from_proto(modes).status()).find("at most 4"), std::string::npos);
  modes.Clear();
  modes.Add(v1::VIEW_SHADOWS_AO);
  modes.Add(v1::VIEW_WORK_IMAGE);
  ASSERT_TRUE(view_modes_from_proto(modes).ok());
  EXPECT_EQ(view_modes_from_proto(modes).value(),
            (std::vector<render::ViewMode>{render::ViewMode::kShadowsAndAo,
                                           render::ViewMode::kWorkImage}));
}

TEST(ProtoConvertTest, ViewerStateGoesOutWithItsEnumsNamed) {
  ViewerState s;
  s.layout = Layout::kQuad;
  s.cameras = default_cameras();
  s.mode = ViewerMode::kScale;
  s.hovered = scene::Handle::kScaleY;
  s.active = scene::Handle::kRotateZ;
  s.quality.encoding = Encoding::kPng;
  s.view_modes = {render::ViewMode::kWorkImage, render::ViewMode::kShaded};
  v1::ViewerState out;
  to_proto(s, &out);
  EXPECT_EQ(out.layout(), v1::LAYOUT_QUAD);
  EXPECT_EQ(out.mode(), v1::MODE_SCALE);
  EXPECT_EQ(out.hovered(), v1::HANDLE_SCALE_Y);
  EXPECT_EQ(out.active(), v1::HANDLE_ROTATE_Z);
  EXPECT_EQ(out.quality().encoding(), v1::ENCODING_PNG);
  ASSERT_EQ(out.view_modes_size(), 2);
  EXPECT_EQ(out.view_modes(0), v1::VIEW_WORK_IMAGE);
  EXPECT_EQ(out.view_modes(1), v1::VIEW_SHADED);
}

TEST(ProtoConvertTest, ViewerModesShowTheirManipulator) {
  EXPECT_EQ(manipulator_mode(ViewerMode::kCamera), scene::ManipulatorMode::kNone);
  EXPECT_EQ(manipulator_mode(ViewerMode::kSelect), scene::ManipulatorMode::kNone);
  EXPECT_EQ(manipulator_mode(ViewerMode::kTranslate), scene::ManipulatorMode::kTranslate);
  EXPECT_EQ(manipulator_mode(ViewerMode::kRotate), scene::ManipulatorMode::kRotate);
  EXPECT_EQ(manipulator_mode(ViewerMode::kScale), scene::ManipulatorMode::kScale);
}

TEST(ProtoConvertTest, LayoutCellCountMatchesItsRectangles) {
  for (Layout l : {Layout::kSingle, Layout::kDual, Layout::kQuad}) {
    EXPECT_EQ(size_t(layout_cell_count(l)), layout_rects(l, 640, 480).size());
  }
}

TEST(ProtoConvertTest, OverlaysApplyWhollyOrNotAtAll) {
  ViewerState s;
  v1::ViewerOverlays o;
  o.set_hide_grid(true);
  o.set_hide_axes(true);
  o.set_show_slice_plane(true);
  o.mutable_slice_plane()->mutable_u()->set_x(1);  // v is zero: no plane
  const scene::Status refused = overlays_from_proto(o, &s);
  EXPECT_EQ(refused.code(), scene::ErrorCode::kInvalidArgument);
  EXPECT_FALSE(s.hide_grid);  // nothing of the refused overlays was applied
  EXPECT_FALSE(s.hide_axes);
  EXPECT_FALSE(s.show_slice);
  o.mutable_slice_plane()->mutable_v()->set_y(2);
  ASSERT_TRUE(overlays_from_proto(o, &s).ok());
  EXPECT_TRUE(s.hide_grid && s.hide_axes && s.show_slice);
  EXPECT_EQ(s.slice.v, glm::vec3(0, 2, 0));
}

TEST(ProtoConvertTest, CameraListsAndImageSizesAreBounded) {
  google::protobuf::RepeatedPtrField<v1::Camera> cameras;
  for (int i = 0; i < 16; ++i) cameras.Add()->mutable_eye()->set_z(5);
  ASSERT_TRUE(cameras_from_proto(cameras).ok());
  EXPECT_EQ(cameras_from_proto(cameras).value().size(), 16u);
  cameras.Add()->mutable_eye()->set_z(5);
  EXPECT_FALSE(cameras_from_proto(cameras).ok());  // 17
  cameras.Clear();
  cameras.Add()->mutable_eye()->set_z(5);
  cameras.Add();  // eye == target
  EXPECT_FALSE(cameras_from_proto(cameras).ok());

  EXPECT_TRUE(check_image_size(1, 1, "image").ok());
  EXPECT_TRUE(check_image_size(kMaxImageSide, kMaxImageSide, "image").ok());
  EXPECT_FALSE(check_image_size(0, 10, "image").ok());
  const scene::Status big = check_image_size(10, kMaxImageSide + 1, "viewer");
  EXPECT_NE(big.message().find("viewer size 10x4097"), std::string::npos) << big.message();
}

TEST(ProtoConvertTest, ErrorCodesMapOneToOne) {
  EXPECT_EQ(to_grpc(scene::Status::invalid("x")).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(to_grpc(scene::Status::not_found("x")).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(to_grpc(scene::Status::precondition("x")).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(to_grpc(scene::Status::precondition("why")).error_message(), "why");
  EXPECT_TRUE(to_grpc(scene::Status()).ok());
}

// Little-endian float32 bytes written out by hand, so a decoder that used the host's
// order, or the wrong stride, would read other numbers.
std::string le_bytes(std::initializer_list<uint32_t> words) {
  std::string s;
  for (uint32_t w : words) {
    for (int b = 0; b < 4; ++b) s.push_back(char((w >> (8 * b)) & 0xffu));
  }
  return s;
}

constexpr uint32_t kOne = 0x3f800000u;       // 1.0f
constexpr uint32_t kMinusTwo = 0xc0000000u;  // -2.0f
constexpr uint32_t kHalf = 0x3f000000u;      // 0.5f
constexpr uint32_t kNaN = 0x7fc00000u;
constexpr uint32_t kInf = 0x7f800000u;

TEST(ProtoConvertTest, PackedDistancePointsAreLittleEndianFloatTriples) {
  v1::DistanceRequest req;
  req.set_points_f32(le_bytes({kOne, kMinusTwo, kHalf, kHalf, 0u, kOne}));
  scene::Result<std::vector<glm::vec3>> points = distance_points_from_proto(req, 10);
  ASSERT_TRUE(points.ok()) << points.status().message();
  ASSERT_EQ(points.value().size(), 2u);
  EXPECT_EQ(points.value()[0], glm::vec3(1.0f, -2.0f, 0.5f));
  EXPECT_EQ(points.value()[1], glm::vec3(0.5f, 0.0f, 1.0f));
  EXPECT_TRUE(distance_reply_packed(req));
}

TEST(ProtoConvertTest, RepeatedDistancePointsStillWork) {
  v1::DistanceRequest req;
  for (float v : {1.0f, 2.0f, 3.0f, -4.0f, 5.0f, -6.0f}) req.add_points(v);
  scene::Result<std::vector<glm::vec3>> points = distance_points_from_proto(req, 10);
  ASSERT_TRUE(points.ok()) << points.status().message();
  ASSERT_EQ(points.value().size(), 2u);
  EXPECT_EQ(points.value()[1], glm::vec3(-4.0f, 5.0f, -6.0f));
  EXPECT_FALSE(distance_reply_packed(req));
}

TEST(ProtoConvertTest, BadDistanceQueriesAreRefusedWithTheReason) {
  auto refusal = [](const v1::DistanceRequest& req, size_t limit = 10) {
    scene::Result<std::vector<glm::vec3>> r = distance_points_from_proto(req, limit);
    return r.ok() ? std::string("(accepted)") : r.status().message();
  };
  v1::DistanceRequest req;
  req.set_points_f32(le_bytes({kOne, kOne, kOne}) + "x");  // 13 bytes
  EXPECT_NE(refusal(req).find("13 bytes, not a multiple of 12"), std::string::npos) << refusal(req);
  req.set_points_f32(le_bytes({kOne, kOne}));  // 8 bytes: a partial point
  EXPECT_NE(refusal(req).find("multiple of 12"), std::string::npos) << refusal(req);

  req.set_points_f32(le_bytes({kOne, kOne, kOne, kOne, kNaN, kOne}));
  EXPECT_NE(refusal(req).find("point 1 has a non-finite"), std::string::npos) << refusal(req);
  req.set_points_f32(le_bytes({kInf, kOne, kOne}));
  EXPECT_NE(refusal(req).find("point 0 has a non-finite"), std::string::npos) << refusal(req);
  req.set_points_f32(le_bytes({kOne, kOne, kInf | 0x80000000u}));  // -inf
  EXPECT_NE(refusal(req).find("point 0 has a non-finite"), std::string::npos) << refusal(req);

  req.set_points_f32(le_bytes({kOne, kOne, kOne, kOne, kOne, kOne, kOne, kOne, kOne}));
  EXPECT_EQ(refusal(req, 3), "(accepted)");
  EXPECT_NE(refusal(req, 2).find("at most 2 points per query; got 3"), std::string::npos)
      << refusal(req, 2);

  req.add_points(1.0f);  // both forms
  req.add_points(1.0f);
  req.add_points(1.0f);
  EXPECT_NE(refusal(req).find("not both"), std::string::npos) << refusal(req);

  v1::DistanceRequest old;
  old.add_points(1.0f);
  old.add_points(2.0f);
  EXPECT_NE(refusal(old).find("x y z triples"), std::string::npos) << refusal(old);
  old.add_points(std::nanf(""));
  EXPECT_NE(refusal(old).find("point 0 has a non-finite"), std::string::npos) << refusal(old);
}

TEST(ProtoConvertTest, EmptyDistanceQueryHasNoPoints) {
  scene::Result<std::vector<glm::vec3>> points = distance_points_from_proto(v1::DistanceRequest(), 10);
  ASSERT_TRUE(points.ok());
  EXPECT_TRUE(points.value().empty());
}

TEST(ProtoConvertTest, WordsGoOutLittleEndian) {
  const float f[2] = {1.0f, -2.0f};
  std::string out;
  words_to_le_bytes(f, 2, &out);
  EXPECT_EQ(out, le_bytes({kOne, kMinusTwo}));
  const uint32_t ids[2] = {7u, 0x01020304u};
  words_to_le_bytes(ids, 2, &out);
  EXPECT_EQ(out, std::string("\x07\0\0\0\x04\x03\x02\x01", 8));
}

}  // namespace
}  // namespace dfm::rpc
