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

}  // namespace
}  // namespace dfm::rpc
