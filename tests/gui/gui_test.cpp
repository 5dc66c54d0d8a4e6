// dfm-gui under a real X server (Xvfb, Mesa GL) against a real dfm-server: the GUI is
// driven through its scripted input mode (--script -, one line at a time on stdin), which
// injects events into the same path as GLFW's callbacks, and the test checks the outcome
// on the server (selection, node transforms) and in the GUI's own screenshots.
#include <gtest/gtest.h>
#include <stb_image.h>
#include <stb_image_write.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <netinet/in.h>
#include <arpa/inet.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <map>
#include <optional>

#include <glm/glm.hpp>

#include "gui/gui_process.h"
#include "mesh/mesh_io.h"
#include "rpc/rpc_test_util.h"
#include "scene/camera.h"

namespace dfm::gui::test {
namespace {

using namespace dfm::rpc::test_util;
using namespace std::chrono_literals;

constexpr uint32_t kMove = 4;  // one_sphere_scene: the rigid transform above the ball
constexpr uint32_t kBall = 5;  // radius 0.8 at (x, 0.8, 0)


struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
  const uint8_t* at(int x, int y) const { return &rgb[(size_t(y) * size_t(width) + size_t(x)) * 3]; }
};

Image load_png(const std::string& path) {
  Image img;
  int channels = 0;
  unsigned char* p = stbi_load(path.c_str(), &img.width, &img.height, &channels, 3);
  if (!p) {
    ADD_FAILURE() << "cannot read " << path;
    return img;
  }
  img.rgb.assign(p, p + size_t(img.width) * size_t(img.height) * 3);
  stbi_image_free(p);
  return img;
}

struct Region {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The selection outline is pure yellow (§5.6); nothing else in one_sphere_scene is: the
// ball is red, the ground grey, the sky blue-grey.
bool yellowish(const uint8_t* p) { return p[0] > 190 && p[1] > 190 && p[2] < 90; }

int count_yellow(const Image& img, const Region& r) {
  int n = 0;
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x) n += yellowish(img.at(x, y));
  return n;
}

// Pixels that differ by more than `tol` in some channel; `saturated` counts those of them
// whose new colour is vivid (a manipulator's red, green, blue or yellow, not shading).
int count_changed(const Image& a, const Image& b, const Region& r, int tol, int* saturated) {
  int n = 0;
  *saturated = 0;
  for (int y = r.y0; y < r.y1; ++y) {
    for (int x = r.x0; x < r.x1; ++x) {
      const uint8_t *p = a.at(x, y), *q = b.at(x, y);
      bool diff = false;
      for (int c = 0; c < 3; ++c) diff |= std::abs(int(p[c]) - int(q[c])) > tol;
      if (!diff) continue;
      ++n;
      const int hi = std::max({q[0], q[1], q[2]}), lo = std::min({q[0], q[1], q[2]});
      *saturated += hi - lo > 120;
    }
  }
  return n;
}

scene::Camera to_scene(const v1::Camera& c) {
  scene::Camera s;
  s.eye = {c.eye().x(), c.eye().y(), c.eye().z()};
  s.target = {c.target().x(), c.target().y(), c.target().z()};
  const glm::vec3 up(c.up().x(), c.up().y(), c.up().z());
  s.up = glm::dot(up, up) > 0 ? up : glm::vec3(0, 1, 0);
  s.fov_y_degrees = c.fov_y() > 0 ? c.fov_y() : 45.0f;
  s.ortho_height = c.ortho_height() > 0 ? c.ortho_height() : 6.0f;
  s.projection = c.projection() == v1::Camera::ORTHOGRAPHIC ? scene::Projection::kOrthographic
                                                             : scene::Projection::kPerspective;
  return s;
}

// The pixel whose centre the world point projects to (inverse of scene::pixel_ray).
glm::vec2 project(const scene::Camera& cam, glm::vec3 p, int w, int h) {
  const glm::vec4 clip = scene::projection_matrix(cam, float(w) / float(h)) * scene::view_matrix(cam) *
                         glm::vec4(p, 1.0f);
  const glm::vec2 ndc(clip.x / clip.w, clip.y / clip.w);
  return {(ndc.x + 1.0f) * 0.5f * float(w) - 0.5f, (1.0f - ndc.y) * 0.5f * float(h) - 0.5f};
}

// The parameter s of the point o + s d (d unit) closest to the ray: the translation drag of
// §5.7.1 keeps this point under the cursor.
float closest_on_line(glm::vec3 o, glm::vec3 d, const scene::Ray& r) {
  const glm::vec3 w0 = o - r.origin;
  const float b = glm::dot(d, r.direction), dd = glm::dot(d, w0), e = glm::dot(r.direction, w0);
  return (b * e - dd) / (1.0f - b * b);
}

// World position of a node's origin: the translations of its rigid-transform ancestors
// (the scene has no rotations).
glm::vec3 world_origin(Stub& stub, uint32_t id) {
  grpc::ClientContext ctx;
  v1::Scene scene;
  EXPECT_TRUE(stub.GetScene(&ctx, v1::GetSceneRequest(), &scene).ok());
  std::map<uint32_t, v1::Node> nodes;
  for (const v1::Node& n : scene.nodes()) nodes[n.id()] = n;
  glm::vec3 p(0.0f);
  for (uint32_t at = id; at && nodes.count(at); at = nodes[at].parent()) {
    const v1::Node& n = nodes[at];
    if (n.kind() != v1::NODE_KIND_RIGID_TRANSFORM) continue;
    for (const v1::Param& q : n.params()) {
      if (q.name() == "translation" && q.value_size() == 3) p += glm::vec3(q.value(0), q.value(1), q.value(2));
      if (q.name() == "rotation" && q.value_size() == 4) {
        EXPECT_NEAR(std::fabs(q.value(3)), 1.0f, 1e-4f) << n.name() << " has a rotation";
      }
    }
  }
  return p;
}

int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(s);
    return 0;
  }
  ::close(s);
  return ntohs(a.sin_port);
}

class GuiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = std::string(DFM_TEST_OUTPUT_DIR) + "/gui";
    ::mkdir(out_.c_str(), 0755);
    std::string error;
    ASSERT_TRUE(xvfb_.start(out_ + "/xvfb.stderr", &error)) << error;
  }

  void TearDown() override {
    if (HasFailure()) {
      std::printf("--- dfm-gui transcript ---\n%s--- dfm-gui stderr ---\n%s\n", gui_.transcript().c_str(),
                  gui_.stderr_text().c_str());
    }
  }

  void start_gui(const std::string& address, const std::string& size = "1100x760") {
    std::string error;
    ASSERT_TRUE(gui_.start({DFM_GUI_BINARY, "--server", address, "--size", size, "--script", "-",
                            "--save-path", out_ + "/gui_scene.json"},
                           {"DISPLAY=" + xvfb_.display(), "LIBGL_ALWAYS_SOFTWARE=1"},
                           out_ + "/dfm-gui.stderr", &error))
        << error;
  }

  // Sends one script line and waits for its acknowledgement; false on "error" or timeout.
  bool run(const std::string& line, std::chrono::milliseconds timeout = 120s, std::string* reply = nullptr) {
    if (!gui_.send(line)) {
      ADD_FAILURE() << "cannot write to dfm-gui: " << line;
      return false;
    }
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string got;
    while (gui_.read_line(&got, std::chrono::duration_cast<std::chrono::milliseconds>(
                                    deadline - std::chrono::steady_clock::now()))) {
      if (reply && (got.rfind("state ", 0) == 0 || got.rfind("item ", 0) == 0)) *reply = got;
      if (got == "ok " + line) return true;
      if (got.rfind("error " + line, 0) == 0) {
        ADD_FAILURE() << got;
        return false;
      }
    }
    ADD_FAILURE() << "no answer to '" << line << "' (dfm-gui " << (gui_.running() ? "running" : "exited")
                  << ")";
    return false;
  }

  // The modeling view's image rectangle in window pixels, from `print`.
  Region view_region() {
    std::string state;
    if (!run("print", 30s, &state)) return {};
    float x = 0, y = 0, w = 0, h = 0;
    const size_t at = state.find("image=");
    if (at == std::string::npos || std::sscanf(state.c_str() + at, "image=%f,%f,%fx%f", &x, &y, &w, &h) != 4) {
      ADD_FAILURE() << "no image rectangle in " << state;
      return {};
    }
    return {int(std::ceil(x)), int(std::ceil(y)), int(x + w), int(y + h)};
  }

  // Where the GUI drew the named widget last UI frame (window pixels), from `ui_where`.
  Region item(const std::string& name) {
    std::string reply;
    if (!run("ui_where " + name, 30s, &reply)) return {};
    float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
    const std::string head = "item " + name + " ";
    if (reply.rfind(head, 0) != 0 ||
        std::sscanf(reply.c_str() + head.size(), "%f %f %f %f", &x0, &y0, &x1, &y1) != 4) {
      ADD_FAILURE() << "no rectangle in " << reply;
      return {};
    }
    return {int(std::lround(x0)), int(std::lround(y0)), int(std::lround(x1)), int(std::lround(y1))};
  }

  // A key=value of the `print` line (the activity runs to the end of the line).
  std::string state_value(const std::string& key) {
    std::string state;
    if (!run("print", 30s, &state)) return "";
    const size_t at = state.find(" " + key + "=");
    if (at == std::string::npos) {
      ADD_FAILURE() << "no " << key << " in " << state;
      return "";
    }
    const size_t from = at + key.size() + 2;
    if (key == "activity") return state.substr(from);
    return state.substr(from, state.find(' ', from) - from);
  }

  // The GUI's viewer on `stub`'s server, found by its client name.
  std::optional<v1::ViewerState> gui_viewer(Stub& stub) {
    for (uint32_t id = 1; id <= 64; ++id) {
      grpc::ClientContext ctx;
      v1::GetViewerRequest req;
      req.set_viewer_id(id);
      v1::ViewerState s;
      if (stub.GetViewer(&ctx, req, &s).ok() && s.client_name() == "dfm-gui") return s;
    }
    return std::nullopt;
  }

  std::string out_;
  XvfbDisplay xvfb_;
  ChildProcess gui_;
};

// Click the sphere: the server reports it selected and the frame outlines it in yellow.
// W: the translation manipulator appears. Drag its x arrow: the node moves along x by
// exactly what keeps the grabbed point under the cursor (§5.7.1), in one undo step. Then the
// keys: Delete, Ctrl+Z, Ctrl+Shift+Z, Ctrl+S.
TEST_F(GuiTest, PickOutlineAndTranslateDrag) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  const std::optional<v1::ViewerState> viewer = gui_viewer(*stub);
  ASSERT_TRUE(viewer) << "no viewer with client_name dfm-gui";
  const int w = int(viewer->width()), h = int(viewer->height());
  ASSERT_GT(w, 200);
  ASSERT_GT(h, 200);
  const scene::Camera cam = to_scene(viewer->cameras(0));
  const Region view = view_region();
  ASSERT_EQ(view.x1 - view.x0, w) << "the frame is shown 1:1 once the viewer follows the view's size";

  const glm::vec3 centre(0.0f, 0.8f, 0.0f);
  const glm::vec2 c = project(cam, centre, w, h);
  ASSERT_TRUE(run("screenshot " + out_ + "/0_unselected.png"));

  // -- pick --
  ASSERT_TRUE(run("key Q"));
  ASSERT_TRUE(run("click " + std::to_string(c.x) + " " + std::to_string(c.y)));
  ASSERT_TRUE(run("wait_idle"));
  {
    const std::optional<v1::ViewerState> s = gui_viewer(*stub);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->selected(), kBall) << "a click on the sphere selects it on the server";
    EXPECT_EQ(s->mode(), v1::MODE_SELECT);
  }
  ASSERT_TRUE(run("screenshot " + out_ + "/1_selected.png"));
  const Image unselected = load_png(out_ + "/0_unselected.png");
  const Image selected = load_png(out_ + "/1_selected.png");
  // The ball's silhouette is a circle of about r = 0.8 / (d tan 22.5°) * h/2 pixels; its
  // one-pixel outline has at least a few hundred pixels at this size.
  const int yellow_before = count_yellow(unselected, view), yellow_after = count_yellow(selected, view);
  EXPECT_LT(yellow_before, 20) << "nothing is selected yet";
  EXPECT_GT(yellow_after - yellow_before, 150) << "the selection outline is yellow";

  // -- the manipulator --
  ASSERT_TRUE(run("key W"));
  ASSERT_TRUE(run("wait_idle"));
  {
    const std::optional<v1::ViewerState> s = gui_viewer(*stub);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->mode(), v1::MODE_TRANSLATE);
  }
  ASSERT_TRUE(run("screenshot " + out_ + "/2_translate.png"));
  const Image translate = load_png(out_ + "/2_translate.png");
  int vivid = 0;
  const int changed = count_changed(selected, translate, view, 60, &vivid);
  EXPECT_GT(changed, 150) << "translate mode draws the manipulator at the ball";
  EXPECT_GT(vivid, 100) << "the arrows are drawn in vivid colours";
  EXPECT_GT(count_yellow(translate, view), 150) << "the outline stays";

  // Find the x arrow along the projection of +x from the centre: the server's hover test
  // (id target, enlarged handles) tells which pixels grab it.
  const glm::vec2 along = glm::normalize(project(cam, centre + glm::vec3(1, 0, 0), w, h) - c);
  float first = -1.0f, last = -1.0f;
  bool manipulate_works = true;
  for (float t = 6.0f; t < 320.0f && manipulate_works; t += 3.0f) {
    const glm::vec2 p = c + along * t;
    grpc::ClientContext ctx;
    v1::ManipulateRequest req;
    req.set_viewer_id(viewer->viewer_id());
    req.set_phase(v1::ManipulateRequest::HOVER);
    req.set_x(p.x);
    req.set_y(p.y);
    v1::ManipulateResponse r;
    const grpc::Status st = stub->Manipulate(&ctx, req, &r);
    if (!st.ok()) {
      ADD_FAILURE() << "Manipulate HOVER: " << st.error_message() << " (code " << int(st.error_code())
                    << "): the server side of manipulators is missing";
      manipulate_works = false;
      break;
    }
    if (r.handle() == v1::HANDLE_TRANSLATE_X) {
      if (first < 0) first = t;
      last = t;
    } else if (first >= 0) {
      break;
    }
  }
  if (manipulate_works) {
    grpc::ClientContext ctx;  // hover nothing again, so the drag starts from a clean state
    v1::ManipulateRequest req;
    req.set_viewer_id(viewer->viewer_id());
    req.set_phase(v1::ManipulateRequest::HOVER);
    req.set_x(1);
    req.set_y(1);
    v1::ManipulateResponse r;
    (void)stub->Manipulate(&ctx, req, &r);
  }
  EXPECT_GE(first, 0.0f) << "no pixel along the projected x axis grabs HANDLE_TRANSLATE_X";
  // Without the server's answer, grab where an arrow would usually be, so the drag and
  // the assertions on its outcome still run (and fail visibly).
  const float grab_t = first >= 0 ? 0.5f * (first + last) : 60.0f;
  const glm::vec2 a = c + along * grab_t, b = a + along * 90.0f;
  const glm::vec3 before = world_origin(*stub, kBall);
  ASSERT_TRUE(run("drag " + std::to_string(a.x) + " " + std::to_string(a.y) + " " + std::to_string(b.x) + " " +
                  std::to_string(b.y) + " 12"));
  ASSERT_TRUE(run("wait_idle"));
  const glm::vec3 after = world_origin(*stub, kBall);
  const float expected = closest_on_line(centre, glm::vec3(1, 0, 0), scene::pixel_ray(cam, b.x, b.y, w, h)) -
                         closest_on_line(centre, glm::vec3(1, 0, 0), scene::pixel_ray(cam, a.x, a.y, w, h));
  // One pixel at the ball's depth, in world units: the tolerance of §5.7.1's promise.
  const float pixel = 2.0f * glm::length(cam.eye - centre) * std::tan(glm::radians(cam.fov_y_degrees) * 0.5f) / float(h);
  EXPECT_GT(expected, 0.3f) << "the test's drag is long enough to mean something";
  EXPECT_NEAR(after.x - before.x, expected, pixel) << "the x arrow drag moved the ball along x";
  EXPECT_NEAR(after.y, before.y, 1e-3f) << "an x drag leaves y alone";
  EXPECT_NEAR(after.z, before.z, 1e-3f) << "an x drag leaves z alone";
  ASSERT_TRUE(run("screenshot " + out_ + "/3_dragged.png"));
  const Image dragged = load_png(out_ + "/3_dragged.png");
  EXPECT_GT(count_yellow(dragged, view), 150) << "the outline follows the ball";

  // The whole drag is one undo step (BEGIN ... END is one group).
  ASSERT_TRUE(run("key ctrl+z"));
  ASSERT_TRUE(run("wait_idle"));
  const glm::vec3 undone = world_origin(*stub, kBall);
  EXPECT_NEAR(undone.x, before.x, 1e-4f) << "Ctrl+Z takes the whole drag back";

  // Delete removes the selection; Ctrl+Z brings it back, Ctrl+Shift+Z removes it again.
  auto ball_exists = [&] {
    grpc::ClientContext ctx;
    v1::GetNodeRequest req;
    req.set_id(kBall);
    v1::Node n;
    return stub->GetNode(&ctx, req, &n).ok();
  };
  ASSERT_TRUE(run("key delete"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_FALSE(ball_exists()) << "Delete removed the selected ball";
  EXPECT_EQ(gui_viewer(*stub)->selected(), 0u) << "and nothing is selected any more";
  ASSERT_TRUE(run("key ctrl+z"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_TRUE(ball_exists()) << "Ctrl+Z restored it";
  ASSERT_TRUE(run("key ctrl+shift+z"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_FALSE(ball_exists()) << "Ctrl+Shift+Z deleted it again";

  // Ctrl+S saves the server's scene into the client's file.
  const std::string saved = out_ + "/gui_scene.json";
  std::remove(saved.c_str());
  ASSERT_TRUE(run("key ctrl+s"));
  ASSERT_TRUE(run("wait_idle"));
  std::ifstream f(saved);
  std::stringstream content;
  content << f.rdbuf();
  EXPECT_EQ(content.str(), save(*stub)) << "the file holds what SaveScene answers";
  EXPECT_FALSE(std::ifstream(saved + ".part").good()) << "the streamed save's temporary file is gone";

  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0) << "dfm-gui exits cleanly";
}

// No server yet: the GUI runs, says so, and retries; once a server listens it connects;
// when that server dies and another takes its place, it reconnects and opens a new viewer.
TEST_F(GuiTest, RetriesUntilAServerListensAndReconnects) {
  const int port = free_port();
  ASSERT_GT(port, 0);
  const std::string address = "127.0.0.1:" + std::to_string(port);
  start_gui(address);
  // The first attempt has failed (the GUI now counts down to the next).
  ASSERT_TRUE(run("wait_link disconnected"));
  std::string state;
  ASSERT_TRUE(run("print", 30s, &state));
  EXPECT_NE(state.find("viewer=0 "), std::string::npos) << state;
  EXPECT_EQ(state.find("link=connected"), std::string::npos) << state;
  ASSERT_TRUE(run("screenshot " + out_ + "/4_no_server.png"));
  EXPECT_TRUE(gui_.running()) << "an unreachable server is not fatal";

  for (int round = 0; round < 2; ++round) {
    std::unique_ptr<rpc::ServerProcess> server = start_server({"--listen", address});
    ASSERT_TRUE(server);
    std::unique_ptr<Stub> stub = connect(server->address());
    ASSERT_TRUE(run("wait_idle 60000")) << "round " << round;
    EXPECT_TRUE(gui_viewer(*stub)) << "the GUI opened a viewer on server " << round;
    server->stop();
  }
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

glm::vec3 eye_of(const v1::Camera& c) { return {c.eye().x(), c.eye().y(), c.eye().z()}; }
glm::vec3 target_of(const v1::Camera& c) { return {c.target().x(), c.target().y(), c.target().z()}; }

// Camera control is client-side math sent with UpdateViewer (§5.2.1): a left drag orbits
// around the centre of interest, the wheel zooms, Ctrl swaps the mode's meaning; in the
// quad layout each cell has its own camera, the fixed Front camera pans but never orbits,
// a click in the Top cell picks through the Top camera and F frames it there.
TEST_F(GuiTest, CameraControlAndQuadLayout) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  std::optional<v1::ViewerState> v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  const float w = float(v->width()), h = float(v->height());
  const v1::Camera main0 = v->cameras(0);
  const float d0 = glm::length(eye_of(main0) - target_of(main0));
  const std::string centre = std::to_string(w * 0.5f) + " " + std::to_string(h * 0.5f);

  // Orbit: 100 pixels to the right in camera mode.
  ASSERT_TRUE(run("drag " + centre + " " + std::to_string(w * 0.5f + 100.0f) + " " +
                  std::to_string(h * 0.5f) + " 10"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  const v1::Camera main1 = v->cameras(0);
  EXPECT_EQ(target_of(main1), target_of(main0)) << "orbiting keeps the centre of interest";
  EXPECT_NEAR(glm::length(eye_of(main1) - target_of(main1)), d0, 1e-3f) << "and the distance to it";
  EXPECT_NEAR(main1.eye().y(), main0.eye().y(), 1e-3f) << "a horizontal drag keeps the elevation";
  const glm::vec3 o0 = eye_of(main0) - target_of(main0), o1 = eye_of(main1) - target_of(main1);
  const float turned = std::fabs(std::atan2(o1.x, o1.z) - std::atan2(o0.x, o0.z));
  EXPECT_NEAR(turned, 0.8f, 0.01f) << "100 pixels at the GUI's 0.008 rad per pixel";
  EXPECT_FALSE(v->selected()) << "a camera drag selects nothing";

  // Wheel: two notches in, 15 % each.
  ASSERT_TRUE(run("scroll " + centre + " 2"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  EXPECT_NEAR(glm::length(eye_of(v->cameras(0)) - target_of(v->cameras(0))), d0 * 0.85f * 0.85f, 1e-3f);

  // Ctrl in translate mode: the left button orbits instead of picking or grabbing.
  ASSERT_TRUE(run("key W"));
  const glm::vec3 eye_before_ctrl = eye_of(v->cameras(0));
  ASSERT_TRUE(run("key_down ctrl"));
  ASSERT_TRUE(run("drag " + centre + " " + std::to_string(w * 0.5f) + " " + std::to_string(h * 0.5f + 40.0f) + " 5"));
  ASSERT_TRUE(run("key_up ctrl"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  EXPECT_GT(glm::length(eye_of(v->cameras(0)) - eye_before_ctrl), 0.1f) << "Ctrl + drag orbits";
  EXPECT_EQ(v->selected(), 0u) << "Ctrl + click in translate mode did not pick";
  EXPECT_EQ(v->mode(), v1::MODE_TRANSLATE);

  // Quad layout: Main Perspective, Front / Left, Top.
  ASSERT_TRUE(run("key C"));
  ASSERT_TRUE(run("layout quad"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  ASSERT_EQ(v->layout(), v1::LAYOUT_QUAD);
  ASSERT_GE(v->cameras_size(), 4);
  EXPECT_EQ(v->cameras(1).name(), "Front");
  EXPECT_EQ(v->cameras(3).name(), "Top");
  const int hw = int(v->width()) / 2, hh = int(v->height()) / 2;
  const int rw = int(v->width()) - hw, rh = int(v->height()) - hh;
  const v1::Camera front0 = v->cameras(1);
  const std::string front_centre = std::to_string(hw + rw / 2) + " " + std::to_string(hh / 2);
  ASSERT_TRUE(run("drag " + front_centre + " " + std::to_string(hw + rw / 2 + 60) + " " +
                  std::to_string(hh / 2 + 30) + " 6"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->cameras(1).SerializeAsString(), front0.SerializeAsString()) << "the Front camera does not orbit";
  ASSERT_TRUE(run("drag " + front_centre + " " + std::to_string(hw + rw / 2 + 50) + " " +
                  std::to_string(hh / 2) + " 5 right"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  const float ortho = front0.ortho_height() > 0 ? front0.ortho_height() : 6.0f;
  EXPECT_NEAR(v->cameras(1).target().x() - front0.target().x(), -50.0f * ortho / float(hh), 1e-3f)
      << "a right drag pans the Front camera with the cursor";
  EXPECT_NEAR(v->cameras(1).eye().z(), front0.eye().z(), 1e-4f) << "keeping its direction";

  // Pick through the Top camera (bottom-right cell).
  const scene::Camera top = to_scene(v->cameras(3));
  const glm::vec2 in_cell = project(top, glm::vec3(0.0f, 0.8f, 0.0f), rw, rh);
  ASSERT_TRUE(run("key Q"));
  ASSERT_TRUE(run("click " + std::to_string(float(hw) + in_cell.x) + " " + std::to_string(float(hh) + in_cell.y)));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->selected(), kBall) << "a click in the Top cell picks through the Top camera";
  // F frames the selection in the viewport clicked last (the Top cell), and only there.
  const v1::Camera main_before_f = v->cameras(0);
  ASSERT_TRUE(run("key F"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  EXPECT_NEAR(glm::length(target_of(v->cameras(3)) - glm::vec3(0.0f, 0.8f, 0.0f)), 0.0f, 1e-3f)
      << "the Top camera looks at the ball's centre";
  EXPECT_EQ(v->cameras(0).SerializeAsString(), main_before_f.SerializeAsString());
  ASSERT_TRUE(run("page scene"));
  ASSERT_TRUE(run("wait_idle"));
  ASSERT_TRUE(run("screenshot " + out_ + "/5_quad.png"));
  // Each cell says which camera it shows, in its top-left corner: light text on a dark
  // plate, over the sky of the Front cell as over the others.
  EXPECT_EQ(state_value("cell_labels"), "Main_Perspective|Front_(ortho)|Left_(ortho)|Top_(ortho)");
  {
    const Image quad = load_png(out_ + "/5_quad.png");
    const Region view = view_region();
    const float scale = float(view.x1 - view.x0) / float(v->width());
    const int corners[4][2] = {{0, 0}, {hw, 0}, {0, hh}, {hw, hh}};
    for (int c = 0; c < 4; ++c) {
      const int x0 = view.x0 + int(float(corners[c][0]) * scale), y0 = view.y0 + int(float(corners[c][1]) * scale);
      int text = 0, plate = 0;
      for (int y = y0 + 3; y < y0 + 20; ++y)
        for (int x = x0 + 3; x < x0 + 60; ++x) {
          const uint8_t* p = quad.at(x, y);
          text += p[0] > 160 && p[1] > 200 && p[2] > 215;  // white, or the active cell's light blue
          plate += p[0] < 60 && p[1] < 60 && p[2] < 70;
        }
      EXPECT_GT(text, 25) << "cell " << c << " has no label text (5_quad.png)";
      EXPECT_GT(plate, 100) << "cell " << c << " has no dark plate behind its label";
    }
  }
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

// The Distance Analysis page puts the slice plane into the 3D view (on the server, as an
// overlay of this viewer) and opens the slice view; the Shader page shows the generated
// shader; while a custom shader serves, a Delete waits for the user's answer to the
// warning instead of replacing it at once.
TEST_F(GuiTest, AnalysisAndShaderPages) {
  std::unique_ptr<rpc::ServerProcess> server = start_server({"--allow-custom-shaders"});
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  std::optional<v1::ViewerState> v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  const int w = int(v->width()), h = int(v->height());
  const glm::vec2 c = project(to_scene(v->cameras(0)), glm::vec3(0.0f, 0.8f, 0.0f), w, h);
  ASSERT_TRUE(run("key Q"));
  ASSERT_TRUE(run("click " + std::to_string(c.x) + " " + std::to_string(c.y)));
  ASSERT_TRUE(run("wait_idle"));

  // Done once the page is drawn, which asks for the overlay and the slice: wait_idle then
  // waits for both.
  ASSERT_TRUE(run("page analysis"));
  ASSERT_TRUE(run("wait_idle"));
  v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->selected(), kBall);
  ASSERT_TRUE(v->overlays().show_slice_plane()) << "the page shows the plane in the 3D view";
  const v1::SliceRequest& plane = v->overlays().slice_plane();
  EXPECT_NEAR(glm::length(glm::vec3(plane.u().x(), plane.u().y(), plane.u().z())), 3.0f, 1e-4f);
  EXPECT_EQ(plane.transfer(), v1::SliceRequest::INSIDE_OUTSIDE);
  ASSERT_TRUE(run("screenshot " + out_ + "/analysis.png"));
  // The slice window (top left): red outside, blue inside the ball and the ground.
  const Image shot = load_png(out_ + "/analysis.png");
  int red = 0, blue = 0;
  for (int y = 90; y < 400 && y < shot.height; ++y) {
    for (int x = 30; x < 340 && x < shot.width; ++x) {
      const uint8_t* p = shot.at(x, y);
      red += p[0] > 200 && p[2] < 150 && p[1] < 150;
      blue += p[2] > 200 && p[0] < 120;
    }
  }
  EXPECT_GT(red, 2000) << "no red (outside) in the slice view";
  EXPECT_GT(blue, 2000) << "no blue (inside) in the slice view";

  ASSERT_TRUE(run("page shader"));
  ASSERT_TRUE(run("wait_idle"));
  ASSERT_TRUE(run("screenshot " + out_ + "/shader.png"));
  // A custom shader, set by another client: the GUI learns it from the event stream.
  grpc::ClientContext ctx;
  v1::ShaderInfo info;
  ASSERT_TRUE(stub->GetShader(&ctx, v1::GetShaderRequest(), &info).ok());
  {
    grpc::ClientContext ctx2;
    v1::SetCustomShaderRequest req;
    req.set_source(info.generated_source());
    v1::SetCustomShaderResponse out;
    ASSERT_TRUE(stub->SetCustomShader(&ctx2, req, &out).ok());
    ASSERT_TRUE(out.ok()) << out.log();
  }
  ASSERT_TRUE(run("wait_shader custom")) << "the SHADER_CHANGED event reached the GUI";
  ASSERT_TRUE(run("wait_idle"));
  ASSERT_TRUE(run("key delete"));
  ASSERT_TRUE(run("wait_warning")) << "Delete asks first while a custom shader serves";
  ASSERT_TRUE(run("wait_idle"));
  ASSERT_TRUE(run("screenshot " + out_ + "/topology_warning.png"));
  grpc::ClientContext ctx3;
  v1::GetNodeRequest req;
  req.set_id(kBall);
  v1::Node node;
  EXPECT_TRUE(stub->GetNode(&ctx3, req, &node).ok()) << "Delete went out despite the custom shader";
  grpc::ClientContext ctx4;
  v1::ShaderInfo still;
  ASSERT_TRUE(stub->GetShader(&ctx4, v1::GetShaderRequest(), &still).ok());
  EXPECT_TRUE(still.custom_active());
}

// The Meshes page: Export (pressed with a scripted click that ImGui sees) runs the job,
// shows its progress bar, and writes the mesh beside the scene file with its report.
TEST_F(GuiTest, MeshesPageExports) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  const std::string mesh = out_ + "/scene.off";
  ::unlink(mesh.c_str());
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  ASSERT_TRUE(run("page meshes"));
  ASSERT_TRUE(run("screenshot " + out_ + "/meshes_page.png"));
  // The Export button, below the export settings (see meshes_page.png).
  const Region import_button = item("meshes:import");
  ASSERT_TRUE(run("ui_press meshes:export"));  // done once the button has seen the release
  ASSERT_TRUE(run("screenshot " + out_ + "/meshes_running.png"));
  // The job writes the whole file before it reports, so once the page has the report the
  // file is complete: it parses as a mesh, every face naming a vertex of the file.
  ASSERT_TRUE(run("wait_job 300000", 330s)) << "the export job finished without an error";
  {
    FILE* f = std::fopen(mesh.c_str(), "rb");
    char head[4] = {};
    const bool off = f && std::fread(head, 1, 3, f) == 3 && std::string(head, 3) == "OFF";
    if (f) std::fclose(f);
    ASSERT_TRUE(off) << "no OFF file at " << mesh;
  }
  const mesh::Result<mesh::TriangleMesh> written = mesh::read_mesh_file(mesh);
  ASSERT_TRUE(written.ok()) << written.status().message();
  const mesh::Status valid = mesh::check_mesh(written.value());
  EXPECT_TRUE(valid.ok()) << (valid.ok() ? "" : valid.message());
  EXPECT_GT(written.value().faces.size(), 100u) << "a ball and the ground take more than a few faces";
  ASSERT_TRUE(run("screenshot " + out_ + "/meshes_done.png"));
  // The report line is green on the page: some bright green text appeared.
  const Image done = load_png(out_ + "/meshes_done.png");
  int green = 0;
  for (int y = import_button.y1; y < std::min(done.height, import_button.y1 + 160); ++y) {
    for (int x = import_button.x0 - 10; x < done.width; ++x) {
      const uint8_t* p = done.at(x, y);
      green += p[1] > 200 && p[0] < 180 && p[2] < 180;
    }
  }
  EXPECT_GT(green, 30) << "no report line under the buttons";
}

// The Materials page (§5.2.3, §5.9): Add checkerboard (a scripted click that ImGui sees)
// adds a material under Lighting; dragging its row onto the ball (ui_drag, ImGui drag and
// drop onto the modeling view) picks the ball and sets its `material`; a drop on the sky
// assigns nothing. The page shows the material's row with a checkered swatch, and the ball
// is no longer its own red.
TEST_F(GuiTest, MaterialsPageDragOntoObject) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  const std::optional<v1::ViewerState> viewer = gui_viewer(*stub);
  ASSERT_TRUE(viewer);
  const int w = int(viewer->width()), h = int(viewer->height());
  const Region view = view_region();
  ASSERT_EQ(view.x1 - view.x0, w) << "the frame is shown 1:1";
  const glm::vec2 ball = project(to_scene(viewer->cameras(0)), glm::vec3(0.0f, 0.8f, 0.0f), w, h);
  const glm::vec2 ball_window(float(view.x0) + ball.x, float(view.y0) + ball.y);

  auto materials = [&] {
    grpc::ClientContext ctx;
    v1::Scene scene;
    EXPECT_TRUE(stub->GetScene(&ctx, v1::GetSceneRequest(), &scene).ok());
    std::vector<v1::Node> out;
    for (const v1::Node& n : scene.nodes())
      if (n.kind() == v1::NODE_KIND_MATERIAL) out.push_back(n);
    return out;
  };
  auto param = [&](uint32_t id, const std::string& name) {
    grpc::ClientContext ctx;
    v1::GetNodeRequest req;
    req.set_id(id);
    v1::Node node;
    EXPECT_TRUE(stub->GetNode(&ctx, req, &node).ok()) << "node " << id;
    for (const v1::Param& p : node.params())
      if (p.name() == name && p.value_size()) return p.value(0);
    ADD_FAILURE() << "node " << id << " has no " << name;
    return -1.0f;
  };
  // The ball's own colour is red (0.9, 0.2, 0.1), lit about (220, 115, 90) at its centre:
  // count such pixels around the centre.
  auto red_pixels = [&](const Image& img) {
    int n = 0;
    for (int y = int(ball_window.y) - 25; y < int(ball_window.y) + 25; ++y)
      for (int x = int(ball_window.x) - 25; x < int(ball_window.x) + 25; ++x) {
        const uint8_t* p = img.at(x, y);
        n += p[0] > 150 && int(p[0]) > int(p[1]) + 60 && int(p[0]) > int(p[2]) + 60;
      }
    return n;
  };

  ASSERT_TRUE(run("page materials"));
  ASSERT_TRUE(run("screenshot " + out_ + "/materials_empty.png"));
  ASSERT_TRUE(materials().empty());
  const int red_before = red_pixels(load_png(out_ + "/materials_empty.png"));
  EXPECT_GT(red_before, 1500) << "the ball is red before (50 x 50 pixels around its centre)";

  // "Add checkerboard": the second button of the row under the page's two lines of text
  // (see materials_empty.png).
  ASSERT_TRUE(run("ui_press Add checkerboard"));
  ASSERT_TRUE(run("wait_idle"));
  std::vector<v1::Node> added = materials();
  ASSERT_EQ(added.size(), 1u) << "Add checkerboard added one material";
  const uint32_t checker = added[0].id();
  EXPECT_EQ(added[0].parent(), 3u) << "under Lighting";
  EXPECT_EQ(param(checker, "type"), 2.0f) << "of type 3D checkerboard";
  EXPECT_EQ(param(kBall, "material"), 0.0f);

  // Drag its row (the list's first) onto the sky first: nothing is assigned.
  const Region row_rect = item("material:" + added[0].name());
  const int row_y = (row_rect.y0 + row_rect.y1) / 2, swatch_x0 = row_rect.x0 + 2;
  const std::string row = std::to_string((row_rect.x0 + row_rect.x1) / 2) + " " + std::to_string(row_y);
  ASSERT_TRUE(run("ui_drag " + row + " " + std::to_string(view.x0 + 20) + " " + std::to_string(view.y0 + 20)));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(param(kBall, "material"), 0.0f) << "a drop on the background assigns nothing";
  EXPECT_EQ(param(7, "material"), 0.0f) << "nor to the ground";

  // Then onto the ball.
  ASSERT_TRUE(run("ui_drag " + row + " " + std::to_string(ball_window.x) + " " + std::to_string(ball_window.y) + " 12"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(param(kBall, "material"), float(checker)) << "the drop picked the ball and assigned the material";
  EXPECT_EQ(param(7, "material"), 0.0f) << "the ground keeps its colour";
  {
    const std::optional<v1::ViewerState> s = gui_viewer(*stub);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->selected(), 0u) << "a drop does not select";
  }
  ASSERT_TRUE(run("screenshot " + out_ + "/materials.png"));
  const Image shot = load_png(out_ + "/materials.png");
  // The row's swatch is a 4 x 4 checker of the defaults 0.8 and 0.2 grey.
  int light = 0, dark = 0;
  for (int y = row_y - 12; y < row_y + 12; ++y)
    for (int x = swatch_x0; x < swatch_x0 + 24; ++x) {
      const uint8_t* p = shot.at(x, y);
      const bool grey = std::abs(int(p[0]) - int(p[1])) < 8 && std::abs(int(p[1]) - int(p[2])) < 8;
      light += grey && p[0] > 180;
      dark += grey && p[0] < 70;
    }
  EXPECT_GT(light, 100) << "the swatch shows the checker's light squares";
  EXPECT_GT(dark, 100) << "and its dark squares";
  EXPECT_LT(red_pixels(shot), red_before / 4) << "the ball shows the checkerboard, not its own red";

  // Delete (the selected material's editor, see materials.png): the server refuses, the
  // ball uses it; the page says why in red, under the Load image row.
  const Region browse = item("materials:browse");
  auto error_text = [&](const Image& img) {
    int n = 0;
    for (int y = browse.y1; y < browse.y1 + 42; ++y)
      for (int x = browse.x0; x < img.width; ++x) {
        const uint8_t* p = img.at(x, y);
        n += p[0] > 200 && p[1] < 150 && p[2] < 140;
      }
    return n;
  };
  EXPECT_LT(error_text(shot), 10) << "no error shown yet";
  ASSERT_TRUE(run("ui_press material:delete"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(materials().size(), 1u) << "a material in use stays";
  ASSERT_TRUE(run("screenshot " + out_ + "/materials_refused.png"));
  EXPECT_GT(error_text(load_png(out_ + "/materials_refused.png")), 60) << "the refusal is shown in red";

  // An image added by another client: its row shows the thumbnail (GetImage), pure green,
  // where a swatch would show the material's grey.
  uint64_t image_revision = 0;
  {
    std::vector<uint8_t> green(16 * 16 * 3);
    for (size_t i = 0; i < green.size(); i += 3) green[i + 1] = 255;
    std::string png;
    ASSERT_TRUE(stbi_write_png_to_func(
        [](void* out, void* data, int size) { static_cast<std::string*>(out)->append(static_cast<char*>(data), size_t(size)); },
        &png, 16, 16, 3, green.data(), 16 * 3));
    grpc::ClientContext ctx;
    v1::AddImageRequest req;
    req.set_name("Green");
    req.set_data(png);
    v1::AddNodeResponse added_image;
    const grpc::Status st = stub->AddImage(&ctx, req, &added_image);
    ASSERT_TRUE(st.ok()) << st.error_message();
    image_revision = added_image.revision();
  }
  // The GUI hears of the image from the event stream; the page then fetches its thumbnail,
  // which wait_idle waits for.
  ASSERT_TRUE(run("wait_scene " + std::to_string(image_revision)));
  ASSERT_TRUE(run("wait_idle"));
  ASSERT_TRUE(run("screenshot " + out_ + "/materials_image.png"));
  {
    const Image img = load_png(out_ + "/materials_image.png");
    int thumb = 0;
    const Region green_row = item("material:Green");
    for (int y = green_row.y0; y < green_row.y1; ++y)
      for (int x = swatch_x0 - 6; x < swatch_x0 + 30; ++x) {
        const uint8_t* p = img.at(x, y);
        thumb += p[1] > 200 && p[0] < 80 && p[2] < 80;
      }
    EXPECT_GT(thumb, 200) << "the image's row shows its green thumbnail";
  }

  ASSERT_TRUE(run("page lighting"));
  ASSERT_TRUE(run("screenshot " + out_ + "/lighting_page.png"));
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

// The settings pages' buttons show whole labels at the common widths (an ImGui tab bar cut
// them to "View...", "Ray..."), and parameters are labelled with the catalogue's display
// names ("AO strength (k1)"), the identifier and doc in the tooltip.
TEST_F(GuiTest, WholePageLabelsAndDisplayNames) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  start_gui(server->address(), "1600x900");
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(state_value("pages_clipped"), "0");
  const char* const pages[] = {"Viewport & Camera", "Scene", "Ray Marching", "Lighting", "Materials",
                               "Distance Analysis", "Shader", "Meshes"};
  for (const char* page : pages) {
    const Region r = item(std::string("page:") + page);
    EXPECT_GT(r.x1 - r.x0, int(std::strlen(page)) * 6) << page << " is narrower than its label";
    EXPECT_LE(r.x1, 1600) << page;
  }
  ASSERT_TRUE(run("page raymarching"));
  ASSERT_TRUE(run("screenshot " + out_ + "/pages_1600.png"));
  // Every widget has the same width, so the row's width follows its label: the display
  // name "AO strength (k1)" is longer than "Hit threshold" (epsilon), where the identifiers
  // ao_k1 and epsilon are the other way round.
  const Region ao = item("param:ao_k1"), eps = item("param:epsilon");
  EXPECT_GT((ao.x1 - ao.x0) - (eps.x1 - eps.x0), 12) << "ao_k1 shows its display name";
  ASSERT_TRUE(run("ui_press page:Lighting"));
  ASSERT_TRUE(run("print"));
  ASSERT_TRUE(run("screenshot " + out_ + "/lighting_1600.png"));
  item("param:specular_exponent");  // the Lighting page is on screen
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

// The connect dialog: an address without a port is refused in the dialog, and Connect
// moves the GUI to another server at run time (a viewer there; the status bar names it).
// The status bar says "idle - last frame N ms" rather than "0.0 fps" once frames stop.
TEST_F(GuiTest, ConnectDialogSwitchesServersAndIdleSaysSo) {
  std::unique_ptr<rpc::ServerProcess> a = start_server();
  std::unique_ptr<rpc::ServerProcess> b = start_server();
  ASSERT_TRUE(a && b);
  std::unique_ptr<Stub> stub_a = connect(a->address()), stub_b = connect(b->address());
  load(*stub_a, one_sphere_scene(0.0f));
  start_gui(a->address(), "1280x800");
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(state_value("pages_clipped"), "0") << "at 1280 pixels too";
  ASSERT_TRUE(run("wait_activity idle 20000"));
  const std::string idle = state_value("activity");
  EXPECT_EQ(idle.rfind("idle - last frame ", 0), 0u) << idle;
  EXPECT_NE(idle.find(" ms"), std::string::npos) << idle;
  ASSERT_TRUE(run("screenshot " + out_ + "/idle_status.png"));

  ASSERT_TRUE(run("ui_press Connect..."));
  ASSERT_TRUE(run("ui_where connect:address"));
  EXPECT_EQ(state_value("dialog"), "connect");
  ASSERT_TRUE(run("ui_set connect:address 127.0.0.1"));
  ASSERT_TRUE(run("ui_press connect:ok"));
  ASSERT_TRUE(run("screenshot " + out_ + "/connect_no_port.png"));
  EXPECT_EQ(state_value("dialog"), "connect") << "the dialog stays open with the reason";
  {
    // The reason, in red, on the line above the buttons.
    const Region ok = item("connect:ok");
    const Image shot = load_png(out_ + "/connect_no_port.png");
    int red = 0;
    for (int y = ok.y0 - 22; y < ok.y0 - 2; ++y)
      for (int x = ok.x0; x < std::min(shot.width, ok.x0 + 500); ++x) {
        const uint8_t* p = shot.at(x, y);
        red += p[0] > 200 && p[1] < 150 && p[2] < 150;
      }
    EXPECT_GT(red, 40) << "no red reason in the dialog (connect_no_port.png)";
  }
  EXPECT_EQ(state_value("server"), a->address()) << "and nothing changed";
  ASSERT_TRUE(run("ui_set connect:cert " + out_ + "/no_such_certificate.pem"));
  ASSERT_TRUE(run("ui_set connect:address " + b->address()));
  ASSERT_TRUE(run("ui_press connect:ok"));
  EXPECT_EQ(state_value("dialog"), "connect") << "an unreadable certificate is refused";
  EXPECT_EQ(state_value("server"), a->address());
  ASSERT_TRUE(run("ui_set connect:cert"));
  ASSERT_TRUE(run("ui_press connect:ok"));
  EXPECT_EQ(state_value("dialog"), "-") << "the dialog closed";
  EXPECT_EQ(state_value("server"), b->address());
  ASSERT_TRUE(run("wait_link connected 30000"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_TRUE(gui_viewer(*stub_b)) << "the GUI opened a viewer on the second server";
  ASSERT_TRUE(run("screenshot " + out_ + "/connected_b.png"));
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

// The file dialog: Save as writes the scene where the dialog says, Open loads a file picked
// from its listing, and the Meshes page's Browse walks into a folder, picks a mesh, and the
// import (fit to 2 units) is selected and framed.
TEST_F(GuiTest, FileDialogsSaveLoadAndImportFramesTheNewObject) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  const std::string dir = out_ + "/dialog";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir + "/meshes");
  {
    // A cube of side 0.5 far from the origin: fit makes it 2 units, on the ground.
    std::ofstream off(dir + "/meshes/cube.off");
    off << "OFF\n8 12 0\n";
    for (int i = 0; i < 8; ++i)
      off << 6.0f + 0.5f * float(i & 1) << " " << 4.0f + 0.5f * float((i >> 1) & 1) << " "
          << -3.0f + 0.5f * float((i >> 2) & 1) << "\n";
    const int quads[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
    for (const auto& q : quads) off << "3 " << q[0] << " " << q[1] << " " << q[2] << "\n3 " << q[0] << " " << q[2] << " " << q[3] << "\n";
  }
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  auto node_count = [&] {
    grpc::ClientContext ctx;
    v1::Scene scene;
    EXPECT_TRUE(stub->GetScene(&ctx, v1::GetSceneRequest(), &scene).ok());
    return scene.nodes_size();
  };
  const int nodes_saved = node_count();

  // Save as: the dialog lists the folder; the name typed there is where the scene goes.
  ASSERT_TRUE(run("ui_press Save as..."));
  EXPECT_EQ(state_value("dialog"), "file_save");
  ASSERT_TRUE(run("ui_set file:dir " + dir));
  ASSERT_TRUE(run("ui_where file:entry:meshes"));  // the folder is listed
  ASSERT_TRUE(run("ui_set file:name saved.json"));
  ASSERT_TRUE(run("screenshot " + out_ + "/file_save.png"));
  ASSERT_TRUE(run("ui_press file:ok"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(state_value("dialog"), "-") << "the dialog closed";
  {
    std::ifstream in(dir + "/saved.json");
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_NE(text.str().find("dfm-scene"), std::string::npos) << "no scene file at " << dir << "/saved.json";
  }

  // Another client adds a node; Open with the saved file brings the saved scene back.
  {
    grpc::ClientContext ctx;
    v1::AddNodeRequest req;
    req.set_kind(v1::NODE_KIND_SPHERE);
    v1::AddNodeResponse r;
    ASSERT_TRUE(stub->AddNode(&ctx, req, &r).ok());
  }
  ASSERT_EQ(node_count(), nodes_saved + 1);
  ASSERT_TRUE(run("ui_press Open..."));
  EXPECT_EQ(state_value("dialog"), "file_load");
  ASSERT_TRUE(run("ui_set file:dir " + dir));
  ASSERT_TRUE(run("ui_press file:entry:saved.json"));  // a click on the file names it
  ASSERT_TRUE(run("screenshot " + out_ + "/file_open.png"));
  ASSERT_TRUE(run("ui_press file:ok"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_EQ(node_count(), nodes_saved) << "the saved scene is back";

  // Import through Browse: into meshes/, pick cube.off, import with the page's fit.
  ASSERT_TRUE(run("page meshes"));
  ASSERT_TRUE(run("ui_press meshes:browse_import"));
  EXPECT_EQ(state_value("dialog"), "file_import");
  ASSERT_TRUE(run("ui_set file:dir " + dir));
  ASSERT_TRUE(run("ui_press file:entry:meshes"));      // walks into the folder
  ASSERT_TRUE(run("ui_where file:entry:cube.off"));    // which lists the mesh
  // (A click on it now would land where the folder's row was a moment ago, a double
  // click to ImGui, which chooses the file at once; a name in the field is as good.)
  ASSERT_TRUE(run("ui_set file:name cube.off"));
  ASSERT_TRUE(run("screenshot " + out_ + "/file_import.png"));
  ASSERT_TRUE(run("ui_press file:ok"));
  EXPECT_EQ(state_value("dialog"), "-") << "the dialog closed";
  ASSERT_TRUE(run("ui_press meshes:import"));
  ASSERT_TRUE(run("wait_job 120000", 150s));
  ASSERT_TRUE(run("wait_idle"));
  std::optional<v1::ViewerState> v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  ASSERT_NE(v->selected(), 0u) << "the import is selected";
  {
    grpc::ClientContext ctx;
    v1::GetNodeRequest req;
    req.set_id(v->selected());
    v1::Node node;
    ASSERT_TRUE(stub->GetNode(&ctx, req, &node).ok());
    EXPECT_EQ(node.kind(), v1::NODE_KIND_DISTANCE_GRID);
  }
  // Framed: the main camera looks at the fitted cube's centre, (0, 1, 0).
  EXPECT_NEAR(glm::length(target_of(v->cameras(0)) - glm::vec3(0.0f, 1.0f, 0.0f)), 0.0f, 0.25f);
  ASSERT_TRUE(run("screenshot " + out_ + "/imported_framed.png"));
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

// Lights are drawn as gizmos over the frame (the server's frame has no lights in it); a
// left drag on one moves the light in the view plane at its depth, so it stays under the
// cursor, in one undo step.
TEST_F(GuiTest, LightGizmoIsDrawnAndDragsTheLight) {
  std::unique_ptr<rpc::ServerProcess> server = start_server();
  ASSERT_TRUE(server);
  std::unique_ptr<Stub> stub = connect(server->address());
  load(*stub, one_sphere_scene(0.0f));
  // "Key" (id 6), moved into the main camera's view.
  const glm::vec3 from(1.5f, 2.2f, 1.0f);
  {
    grpc::ClientContext ctx;
    v1::SetParamsRequest req;
    req.set_id(6);
    v1::Param* p = req.add_params();
    p->set_name("position");
    for (int k = 0; k < 3; ++k) p->add_value(from[k]);
    v1::EditResponse r;
    ASSERT_TRUE(stub->SetParams(&ctx, req, &r).ok());
  }
  start_gui(server->address());
  ASSERT_TRUE(run("wait_idle"));
  const std::optional<v1::ViewerState> v = gui_viewer(*stub);
  ASSERT_TRUE(v);
  const Region view = view_region();
  ASSERT_EQ(view.x1 - view.x0, int(v->width())) << "the frame is shown 1:1";
  const scene::Camera cam = to_scene(v->cameras(0));
  const glm::vec2 at = project(cam, from, int(v->width()), int(v->height()));
  const std::string lights = state_value("lights");
  float gx = 0, gy = 0;
  ASSERT_EQ(std::sscanf(lights.c_str(), "6:0@%f,%f", &gx, &gy), 2) << lights;
  EXPECT_NEAR(gx, float(view.x0) + at.x + 0.5f, 1.0f) << "the gizmo sits where the light projects";
  EXPECT_NEAR(gy, float(view.y0) + at.y + 0.5f, 1.0f);
  ASSERT_TRUE(run("screenshot " + out_ + "/light_gizmo.png"));
  {
    const Image img = load_png(out_ + "/light_gizmo.png");
    int sun = 0;
    for (int y = int(gy) - 12; y <= int(gy) + 12; ++y)
      for (int x = int(gx) - 12; x <= int(gx) + 12; ++x) {
        const uint8_t* p = img.at(x, y);
        sun += p[0] > 230 && p[1] > 180 && p[2] < 120;
      }
    EXPECT_GT(sun, 40) << "a yellow sun at the light (light_gizmo.png)";
  }
  auto light_position = [&] {
    grpc::ClientContext ctx;
    v1::GetNodeRequest req;
    req.set_id(6);
    v1::Node node;
    EXPECT_TRUE(stub->GetNode(&ctx, req, &node).ok());
    for (const v1::Param& p : node.params())
      if (p.name() == "position" && p.value_size() == 3) return glm::vec3(p.value(0), p.value(1), p.value(2));
    ADD_FAILURE() << "the light has no position";
    return glm::vec3(0.0f);
  };
  ASSERT_TRUE(run("coords window"));
  ASSERT_TRUE(run("drag " + std::to_string(gx) + " " + std::to_string(gy) + " " + std::to_string(gx + 60) + " " +
                  std::to_string(gy + 30) + " 8"));
  ASSERT_TRUE(run("wait_idle"));
  const glm::vec3 moved = light_position();
  const glm::vec2 now = project(cam, moved, int(v->width()), int(v->height()));
  EXPECT_NEAR(now.x - at.x, 60.0f, 0.5f) << "the light followed the cursor";
  EXPECT_NEAR(now.y - at.y, 30.0f, 0.5f);
  const glm::vec3 fwd = glm::normalize(cam.target - cam.eye);
  EXPECT_NEAR(glm::dot(moved - cam.eye, fwd), glm::dot(from - cam.eye, fwd), 1e-3f) << "at its depth";
  const std::optional<v1::ViewerState> after = gui_viewer(*stub);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->cameras(0).SerializeAsString(), v->cameras(0).SerializeAsString()) << "the camera did not orbit";
  ASSERT_TRUE(run("key ctrl+z"));
  ASSERT_TRUE(run("wait_idle"));
  EXPECT_NEAR(glm::length(light_position() - from), 0.0f, 1e-5f) << "one undo step takes it back";
  ASSERT_TRUE(run("quit"));
  EXPECT_EQ(gui_.wait_exit(15s), 0);
}

}  // namespace
}  // namespace dfm::gui::test
