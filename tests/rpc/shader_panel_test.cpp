// The shader panel (§5.2.4) against a real dfm-server: the generated shader, custom
// shaders with itemized compile errors, the loop cap and the frame budget, and the
// PERMISSION_DENIED without --allow-custom-shaders.
#include <gtest/gtest.h>

#include <sstream>

#include <glm/glm.hpp>

#include "rpc_test_util.h"

namespace dfm::rpc {
namespace {

using namespace test_util;
using namespace std::chrono_literals;

constexpr uint32_t kMove = 4;  // the rigid transform of one_sphere_scene

v1::ShaderInfo get_shader(Stub& stub) {
  grpc::ClientContext ctx;
  v1::ShaderInfo out;
  const grpc::Status st = stub.GetShader(&ctx, v1::GetShaderRequest(), &out);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return out;
}

grpc::Status set_custom(Stub& stub, const std::string& source, v1::SetCustomShaderResponse* out,
                        uint64_t topology = 0) {
  grpc::ClientContext ctx;
  v1::SetCustomShaderRequest req;
  req.set_source(source);
  req.set_topology_revision(topology);
  return stub.SetCustomShader(&ctx, req, out);
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> lines;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string join_lines(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

// The 0-based index of the first line containing `needle`.
size_t find_line(const std::vector<std::string>& lines, const std::string& needle) {
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].find(needle) != std::string::npos) return i;
  }
  ADD_FAILURE() << "no line contains " << needle;
  return 0;
}

// The generated source with a statement inserted as the first line of main().
std::string with_main_prologue(const std::string& generated, const std::string& statement,
                               int* inserted_line = nullptr) {
  std::vector<std::string> lines = split_lines(generated);
  const size_t main_line = find_line(lines, "void main()");
  EXPECT_NE(lines[main_line].find('{'), std::string::npos) << "main's brace moved";
  lines.insert(lines.begin() + long(main_line) + 1, statement);
  if (inserted_line) *inserted_line = int(main_line) + 2;  // 1-based
  return join_lines(lines);
}

void move_ball(Stub& stub, float x) {
  grpc::ClientContext ctx;
  v1::SetParamsRequest req;
  req.set_id(kMove);
  auto* p = req.add_params();
  p->set_name("translation");
  p->add_value(x);
  p->add_value(0.8f);
  p->add_value(0.0f);
  v1::EditResponse out;
  ASSERT_TRUE(stub.SetParams(&ctx, req, &out).ok());
}

uint64_t add_sphere(Stub& stub) {
  grpc::ClientContext ctx;
  v1::AddNodeRequest req;
  req.set_kind(v1::NODE_KIND_SPHERE);
  v1::AddNodeResponse out;
  const grpc::Status st = stub.AddNode(&ctx, req, &out);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return out.revision();
}

// The top-left pixel of a raw frame.
glm::ivec3 corner(const v1::Frame& f) {
  const auto& d = f.data();
  return {uint8_t(d[0]), uint8_t(d[1]), uint8_t(d[2])};
}

TEST(ShaderPanel, CustomShaderIsRefusedWithoutTheFlag) {
  auto server = start_server();
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  load(*stub, one_sphere_scene(0));
  const v1::ViewerState viewer = open_viewer(*stub, 32, 24, v1::ENCODING_RAW_RGB);
  auto frames = read_frames(*stub, viewer.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  const v1::ShaderInfo before = get_shader(*stub);
  EXPECT_FALSE(before.custom_allowed());
  EXPECT_FALSE(before.custom_active());
  EXPECT_NE(before.generated_source().find("void main()"), std::string::npos);
  EXPECT_NE(before.generated_source().find("dfm_scene"), std::string::npos);

  v1::SetCustomShaderResponse out;
  const grpc::Status st = set_custom(*stub, before.generated_source(), &out);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_NE(st.error_message().find("--allow-custom-shaders"), std::string::npos);
  const v1::ShaderInfo after = get_shader(*stub);
  EXPECT_FALSE(after.custom_active());
  EXPECT_EQ(after.program_generation(), before.program_generation());
}

TEST(ShaderPanel, BrokenShaderReportsItsLinesAndTheLastGoodOneKeepsServing) {
  auto server = start_server({"--allow-custom-shaders"});
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  load(*stub, one_sphere_scene(0));
  const v1::ViewerState viewer = open_viewer(*stub, 96, 72, v1::ENCODING_RAW_RGB);
  auto frames = read_frames(*stub, viewer.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  const v1::ShaderInfo generated = get_shader(*stub);
  ASSERT_TRUE(generated.custom_allowed());

  // A good custom shader first: the background turns magenta.
  const std::string sky = "o_color = vec4(pow(background, vec3(1.0 / 2.2)), 1.0);";
  std::string magenta = generated.generated_source();
  const size_t at = magenta.find(sky);
  ASSERT_NE(at, std::string::npos) << "raymarch.frag's background line changed";
  magenta.replace(at, sky.size(), "o_color = vec4(1.0, 0.0, 1.0, 1.0);");
  v1::SetCustomShaderResponse good;
  ASSERT_TRUE(set_custom(*stub, magenta, &good).ok());
  ASSERT_TRUE(good.ok()) << good.log();
  EXPECT_TRUE(good.shader().custom_active());
  const auto custom_frame = frames->wait_for([](const v1::Frame& f) {
    return f.custom_shader() && corner(f) == glm::ivec3(255, 0, 255);
  });
  ASSERT_TRUE(custom_frame) << "no magenta frame from the custom shader";

  // Now a broken one, with errors on two known lines.
  int line_a = 0;
  std::string broken = with_main_prologue(magenta, "  float dfm_t1 = undeclared_thing_a;", &line_a);
  std::vector<std::string> lines = split_lines(broken);
  const size_t last = find_line(lines, "o_color = vec4(1.0, 0.0, 1.0, 1.0);");
  lines[last] += " vec3 dfm_t2 = undeclared_thing_b;";
  broken = join_lines(lines);
  const int line_b = int(last) + 1;
  v1::SetCustomShaderResponse bad;
  ASSERT_TRUE(set_custom(*stub, broken, &bad).ok());
  EXPECT_FALSE(bad.ok());
  bool saw_a = false, saw_b = false;
  for (const auto& d : bad.diagnostics()) {
    if (d.severity() != "error") continue;
    if (d.message().find("undeclared_thing_a") != std::string::npos) {
      saw_a = true;
      EXPECT_EQ(int(d.line()), line_a) << d.message();
    }
    if (d.message().find("undeclared_thing_b") != std::string::npos) {
      saw_b = true;
      EXPECT_EQ(int(d.line()), line_b) << d.message();
    }
  }
  EXPECT_TRUE(saw_a && saw_b) << bad.log();
  // The magenta shader still serves, through edits.
  const v1::ShaderInfo still = get_shader(*stub);
  EXPECT_TRUE(still.custom_active());
  EXPECT_EQ(still.custom_source(), magenta);
  move_ball(*stub, 1.0f);
  const auto after = frames->wait_for([&](const v1::Frame& f) {
    return f.sequence() > custom_frame->sequence() && f.scene_revision() > custom_frame->scene_revision();
  });
  ASSERT_TRUE(after) << "no frame after the edit";
  EXPECT_TRUE(after->custom_shader());
  EXPECT_EQ(corner(*after), glm::ivec3(255, 0, 255));

  // A loop the server cannot bound is refused before compiling, naming its line.
  std::string macro = generated.generated_source();
  macro.insert(macro.find('\n') + 1, "#define SPIN for (;;) {}\n");
  v1::SetCustomShaderResponse refused;
  ASSERT_TRUE(set_custom(*stub, macro, &refused).ok());
  EXPECT_FALSE(refused.ok());
  ASSERT_GE(refused.diagnostics_size(), 1);
  EXPECT_EQ(refused.diagnostics(0).line(), 2u) << refused.diagnostics(0).message();

  // Regenerate: the generated shader serves again.
  grpc::ClientContext ctx;
  v1::ShaderInfo regenerated;
  ASSERT_TRUE(stub->RegenerateShader(&ctx, v1::RegenerateShaderRequest(), &regenerated).ok());
  EXPECT_FALSE(regenerated.custom_active());
  const auto plain = frames->wait_for([&](const v1::Frame& f) {
    return f.sequence() > after->sequence() && !f.custom_shader();
  });
  ASSERT_TRUE(plain);
  EXPECT_NE(corner(*plain), glm::ivec3(255, 0, 255));
}

// A custom shader that overruns the frame budget on any GPU: its loop asks for 10^9
// iterations (the loop cap ends it after 65,536), each a chain of 64 dependent sines, so
// a pixel costs about 4 million sines one after another. Parallel hardware cannot shorten
// a dependent chain: even at one sine per clock cycle of a 3 GHz GPU a pixel takes over
// 1 ms per band, 16 bands over 20 ms, against a budget of 5 ms (llvmpipe: a few hundred
// milliseconds for the first band). The result is compared with a uniform, so the
// compiler cannot prove the work dead.
std::string overrunning_statement() {
  std::string chain;
  for (int i = 0; i < 64; ++i) chain += " dfm_acc = sin(dfm_acc * 1.37 + float(k) * u_eye.x);";
  return "  float dfm_acc = 0.0; for (int k = 0; k < 1000000000; ++k) {" + chain +
         " } if (dfm_acc > u_eye.z + 1e6 * u_eye.x) discard;";
}

TEST(ShaderPanel, SlowShaderIsCappedAndItsFramesAbandoned) {
  auto server = start_server({"--allow-custom-shaders", "--frame-budget-ms", "5"});
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  load(*stub, one_sphere_scene(0));
  const int width = 64, height = 48;  // 16 bands of 3 rows
  const v1::ViewerState viewer = open_viewer(*stub, width, height, v1::ENCODING_RAW_RGB);
  auto frames = read_frames(*stub, viewer.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame& f) { return !f.abandoned(); }));
  v1::SetCustomShaderResponse out;
  ASSERT_TRUE(set_custom(*stub, with_main_prologue(get_shader(*stub).generated_source(),
                                                   overrunning_statement()),
                         &out).ok());
  ASSERT_TRUE(out.ok()) << out.log();
  const auto abandoned = frames->wait_for([](const v1::Frame& f) { return f.abandoned(); }, 120s);
  ASSERT_TRUE(abandoned) << "no abandoned frame";
  EXPECT_TRUE(abandoned->custom_shader());
  // At least the first band is drawn before the budget is checked, never the whole frame.
  EXPECT_GT(abandoned->abandoned_at_row(), 0u);
  EXPECT_LT(abandoned->abandoned_at_row(), uint32_t(height));
  EXPECT_EQ(abandoned->abandoned_at_row() % 3, 0u) << "not at a band's edge";
  EXPECT_NE(abandoned->notice().find("abandoned"), std::string::npos);
  // The rows below the cut are black.
  const size_t bottom = (size_t(height - 1) * size_t(width)) * 3;
  EXPECT_EQ(uint8_t(abandoned->data()[bottom]) + uint8_t(abandoned->data()[bottom + 1]), 0);
  // The server keeps serving, and going back to the generated shader restores frames.
  EXPECT_EQ(info(*stub).scene_revision(), abandoned->scene_revision());
  grpc::ClientContext ctx;
  v1::ShaderInfo regenerated;
  ASSERT_TRUE(stub->RegenerateShader(&ctx, v1::RegenerateShaderRequest(), &regenerated).ok());
  const auto healthy = frames->wait_for([&](const v1::Frame& f) {
    return f.sequence() > abandoned->sequence() && !f.custom_shader() && !f.abandoned();
  }, 120s);
  EXPECT_TRUE(healthy);
}

TEST(ShaderPanel, TopologyEditReplacesTheCustomShaderAndSaysSo) {
  auto server = start_server({"--allow-custom-shaders"});
  ASSERT_TRUE(server);
  auto stub = connect(server->address());
  load(*stub, one_sphere_scene(0));
  auto events = read_events(*stub);
  const v1::ViewerState viewer = open_viewer(*stub, 64, 48, v1::ENCODING_RAW_RGB);
  auto frames = read_frames(*stub, viewer.viewer_id());
  ASSERT_TRUE(frames->wait_for([](const v1::Frame&) { return true; }));
  const v1::ShaderInfo generated = get_shader(*stub);
  v1::SetCustomShaderResponse out;
  ASSERT_TRUE(set_custom(*stub, generated.generated_source(), &out, generated.topology_revision()).ok());
  ASSERT_TRUE(out.ok()) << out.log();
  ASSERT_TRUE(events->wait_for([](const v1::SceneEvent& e) {
    return e.kind() == v1::SceneEvent::SHADER_CHANGED &&
           e.message().find("custom shader is serving") != std::string::npos;
  }));
  // A parameter edit keeps it; a topology edit replaces it.
  move_ball(*stub, 0.5f);
  const uint64_t moved = info(*stub).scene_revision();
  const auto kept = frames->wait_for([&](const v1::Frame& f) { return f.scene_revision() >= moved; });
  ASSERT_TRUE(kept);
  EXPECT_TRUE(kept->custom_shader());
  EXPECT_TRUE(get_shader(*stub).custom_active());
  const uint64_t revision = add_sphere(*stub);
  const auto replaced = events->wait_for([](const v1::SceneEvent& e) {
    return e.kind() == v1::SceneEvent::SHADER_CHANGED &&
           e.message().find("replaced") != std::string::npos;
  });
  ASSERT_TRUE(replaced) << "no SHADER_CHANGED event for the topology edit";
  EXPECT_EQ(replaced->revision(), revision);
  const v1::ShaderInfo now = get_shader(*stub);
  EXPECT_FALSE(now.custom_active());
  EXPECT_TRUE(now.custom_source().empty());
  EXPECT_GT(now.topology_revision(), generated.topology_revision());
  EXPECT_NE(now.generated_source(), generated.generated_source());
  // The old source is stale now: refused by its topology, and by its parameter block.
  v1::SetCustomShaderResponse stale;
  EXPECT_EQ(set_custom(*stub, generated.generated_source(), &stale, generated.topology_revision())
                .error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);
  ASSERT_TRUE(set_custom(*stub, generated.generated_source(), &stale).ok());
  EXPECT_FALSE(stale.ok());
  EXPECT_NE(stale.log().find("parameter block"), std::string::npos) << stale.log();
  EXPECT_FALSE(get_shader(*stub).custom_active());
  const auto plain = frames->wait_for([&](const v1::Frame& f) { return f.scene_revision() >= revision; });
  ASSERT_TRUE(plain);
  EXPECT_FALSE(plain->custom_shader());
}

}  // namespace
}  // namespace dfm::rpc
