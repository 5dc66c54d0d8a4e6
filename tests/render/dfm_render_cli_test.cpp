// dfm-render as a user runs it: a real process, real files, exit codes and messages.
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <vector>
#include <string>

#include <gtest/gtest.h>

#include "render/image_io.h"
#include "scene/demo_scene.h"
#include "scene/serialization.h"

namespace {

struct ProcessResult {
  int status;
  std::string output;  // stdout and stderr
};

ProcessResult run_cli(const std::string& args) {
  const std::string cmd = std::string(DFM_RENDER_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ProcessResult r{-1, ""};
  if (!p) return r;
  char buf[512];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.output.append(buf, n);
  const int status = pclose(p);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

const std::string kOut = DFM_TEST_OUTPUT_DIR;

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

TEST(DfmRenderCli, RendersTheDemoSceneOnEveryBackend) {
  for (const char* backend : {"auto", "egl", "egl-device", "egl-surfaceless", "osmesa"}) {
    const std::string png = kOut + "/cli_demo_" + backend + ".png";
    std::remove(png.c_str());
    const ProcessResult r = run_cli("-o " + png + " --width 64 --height 48 --backend " + backend);
    ASSERT_EQ(r.status, 0) << r.output;
    EXPECT_NE(r.output.find("GL_RENDERER"), std::string::npos) << r.output;  // never silent
    dfm::scene::Result<dfm::render::Image> read = dfm::render::read_image_rgb(png);
    ASSERT_TRUE(read.ok()) << (read.ok() ? "" : read.status().message());
    const dfm::render::Image img = read.ok() ? read.value() : dfm::render::Image{};
    EXPECT_EQ(img.width, 64);
    EXPECT_EQ(img.height, 48);
  }
}

TEST(DfmRenderCli, RendersASceneFile) {
  const std::string scene = kOut + "/cli_scene.json", png = kOut + "/cli_scene.png";
  write(scene, dfm::scene::save_scene_json(dfm::scene::make_demo_scene()));
  const ProcessResult r = run_cli(scene + " -o " + png + " --width 40 --height 30");
  ASSERT_EQ(r.status, 0) << r.output;
  dfm::scene::Result<dfm::render::Image> read = dfm::render::read_image_rgb(png);
  ASSERT_TRUE(read.ok()) << (read.ok() ? "" : read.status().message());
  const dfm::render::Image img = read.ok() ? read.value() : dfm::render::Image{};
  EXPECT_EQ(img.width, 40);
}

TEST(DfmRenderCli, WritesJpegForJpgNames) {
  const std::string jpg = kOut + "/cli_demo.jpg";
  std::remove(jpg.c_str());
  const ProcessResult r = run_cli("-o " + jpg + " --width 64 --height 48");
  ASSERT_EQ(r.status, 0) << r.output;
  std::ifstream f(jpg, std::ios::binary);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  dfm::scene::Result<dfm::render::Image> read = dfm::render::decode_jpeg(bytes);
  ASSERT_TRUE(read.ok()) << (read.ok() ? "" : read.status().message());
  const dfm::render::Image img = read.ok() ? read.value() : dfm::render::Image{};
  EXPECT_EQ(img.width, 64);
  EXPECT_EQ(img.height, 48);
}

TEST(DfmRenderCli, BadInputIsAClearErrorAndWritesNothing) {
  const std::string png = kOut + "/cli_bad.png";
  std::remove(png.c_str());
  const std::string damaged = kOut + "/cli_damaged.json";
  std::string text = dfm::scene::save_scene_json(dfm::scene::make_demo_scene());
  write(damaged, text.substr(0, text.size() / 2));
  struct Case { std::string args; int status; const char* message; };
  const Case cases[] = {
      {"--width 64", 2, "-o OUT.png is required"},
      {"-o " + png + " --width 0", 2, "--width must be"},
      {"-o " + png + " --height abc", 2, "--height must be"},
      {"-o " + png + " --backend vulkan", 2, "unknown backend"},
      {"-o " + png + " --frobnicate", 2, "unknown option"},
      {"-o " + png + " --camera 1,2,3", 2, "--camera takes"},
      {kOut + "/no_such_scene.json -o " + png, 1, "cannot open"},
      {damaged + " -o " + png, 1, "damaged or truncated"},
      {"-o " + png + " --select Nobody", 1, "no node named 'Nobody'"},
      {"-o " + png + " --view-mode xray", 2, "--view-mode takes"},
      {"-o " + png + " --supersample 3", 2, "--supersample takes"},
  };
  for (const Case& c : cases) {
    const ProcessResult r = run_cli(c.args);
    EXPECT_EQ(r.status, c.status) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(std::ifstream(png).good()) << c.args;
  }
}

// The frame a viewer gets: --select outlines the named object in pure yellow, which the
// demo scene has nowhere else; --overlays adds the grid and axes; a clean still has none.
TEST(DfmRenderCli, SelectOutlinesAndOverlaysDecorateTheViewersFrame) {
  auto render = [](const std::string& name, const std::string& flags) {
    const std::string png = kOut + "/cli_" + name + ".png";
    const ProcessResult r = run_cli("-o " + png + " --width 160 --height 120 " + flags);
    EXPECT_EQ(r.status, 0) << r.output;
    dfm::scene::Result<dfm::render::Image> read = dfm::render::read_image_rgb(png);
    EXPECT_TRUE(read.ok()) << (read.ok() ? "" : read.status().message());
    const dfm::render::Image img = read.ok() ? read.value() : dfm::render::Image{};
    return img;
  };
  auto yellow = [](const dfm::render::Image& img) {
    int n = 0;
    for (size_t i = 0; i + 2 < img.pixels.size(); i += 3) {
      n += img.pixels[i] == 255 && img.pixels[i + 1] == 221 && img.pixels[i + 2] == 0;
    }
    return n;
  };
  const dfm::render::Image still = render("still", "");
  const dfm::render::Image selected = render("selected", "--select Sphere");
  const dfm::render::Image decorated = render("overlays", "--overlays");
  EXPECT_EQ(yellow(still), 0);
  EXPECT_GT(yellow(selected), 40) << "the sphere's outline";
  ASSERT_EQ(still.pixels.size(), decorated.pixels.size());
  size_t changed = 0;
  for (size_t i = 0; i < still.pixels.size(); ++i) changed += still.pixels[i] != decorated.pixels[i];
  EXPECT_GT(changed, 300u) << "grid and axes";
}

TEST(DfmRenderCli, HelpListsEveryFlag) {
  const ProcessResult r = run_cli("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* flag : {"--output", "--width", "--height", "--backend", "--camera",
                           "--overlays", "--select", "--view-mode", "--supersample"})
    EXPECT_NE(r.output.find(flag), std::string::npos) << flag;
}

}  // namespace
