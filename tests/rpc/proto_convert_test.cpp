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
