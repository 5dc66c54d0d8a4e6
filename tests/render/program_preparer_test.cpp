// Preparing a topology's programs off the render thread on GL (render/view_backend.h
// ProgramPreparer, issue 17): which edits are prepared (those that would compile), a
// preparer made and run on a thread of its own in a context of its own, and the backend
// that serves still working after it, with the prepared topology loaded and drawn. On every
// backend. Mesa's shader cache goes to a directory of the test's own.
#include <cstdlib>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "codegen/shader_generator.h"
#include "render/status_test_util.h"
#include "render/test_scenes.h"
#include "render/view_backend.h"
#include "scene/camera.h"
#include "scene/demo_scene.h"
#include "scene/flatten.h"

namespace dfm::render {
namespace {

using testing::kBackends;

// Spheres, each under its own rigid transform, on a row along x behind the test's camera:
// the templates program.
scene::SceneGraph placed_spheres(int n) {
  scene::SceneGraph g;
  for (int i = 0; i < n; ++i) {
    testing::rigid(g, {float(i) * 1.5f - float(n) * 0.75f, 0, 10}, {0, 0, 0, 1},
                   testing::add(g, scene::NodeKind::kSphere, {{"radius", {0.5f}}}));
  }
  return g;
}

class ProgramPreparerTest : public ::testing::TestWithParam<BackendKind> {
 protected:
  void SetUp() override {
    const std::string dir = ::testing::TempDir() + "dfm_preparer_cache";
    setenv("MESA_SHADER_CACHE_DIR", dir.c_str(), 1);
    unsetenv("MESA_SHADER_CACHE_DISABLE");
  }
  void TearDown() override { unsetenv("MESA_SHADER_CACHE_DISABLE"); }
};

TEST_P(ProgramPreparerTest, ANewShapeIsPreparedOnAnotherThreadAndThenServed) {
  scene::Result<std::unique_ptr<ViewBackend>> made = create_gl_view_backend(GetParam());
  ASSERT_TRUE(made.ok()) << made.status().message();
  ViewBackend& backend = *made.value();

  scene::SceneGraph g = placed_spheres(60);
  const scene::FlatScene spheres = scene::flatten_scene(g);
  ASSERT_EQ(codegen::choose_evaluation(spheres), codegen::SceneEvaluation::kTemplates);
  ASSERT_TRUE(testing::succeeded(backend.set_scene(spheres)));

  // One more sphere under a transform: the program serving fits it, nothing to prepare.
  scene::SceneGraph more = g;
  testing::rigid(more, {0, 2, 10}, {0, 0, 0, 1}, testing::add(more, scene::NodeKind::kSphere, {{"radius", {0.4f}}}));
  EXPECT_FALSE(backend.prepares_off_thread(scene::flatten_scene(more)));

  // A torus in front of the camera: a new template, so a compile, prepared elsewhere.
  scene::SceneGraph torus = g;
  const scene::NodeId t = testing::add(torus, scene::NodeKind::kTorus,
                                       {{"outer_radius", {1.0f}}, {"inner_radius", {0.4f}}});
  testing::rigid(torus, {0, 0, 0}, glm::vec4(1, 0, 0, 1), t);
  const scene::FlatScene with_torus = scene::flatten_scene(torus);
  EXPECT_TRUE(backend.prepares_off_thread(with_torus));

  // As the engine does: made, used and destroyed on a thread of its own.
  scene::Status prepared = scene::Status::precondition("never ran");
  std::string error;
  std::thread worker([&] {
    std::unique_ptr<ProgramPreparer> preparer = backend.make_preparer(&error);
    if (preparer) prepared = preparer->prepare(with_torus);
  });
  worker.join();
  ASSERT_TRUE(error.empty()) << error;
  EXPECT_TRUE(testing::succeeded(prepared));

  // The serving backend is untouched by the other context, and loads and draws the torus.
  const uint64_t generation = backend.program_generation();
  ASSERT_TRUE(testing::succeeded(backend.set_scene(with_torus)));
  EXPECT_EQ(backend.program_generation(), generation + 1);
  auto shared_flat = std::make_shared<const scene::FlatScene>(with_torus);
  backend.show(std::make_shared<const scene::SceneGraph>(torus), shared_flat, torus.render_settings(), 1);
  ViewRequest request;
  request.width = 64;
  request.height = 48;
  scene::Camera camera = scene::demo_camera();
  camera.eye = {0, 0, 5};
  camera.target = {0, 0, 0};
  request.cells = {ViewCell{0, 0, 64, 48, camera, ViewMode::kShaded}};
  ViewImage image;
  ASSERT_TRUE(testing::succeeded(backend.render(request, &image)));
  ASSERT_EQ(image.ids.size(), size_t(64 * 48));
  // The image's centre looks through the torus's hole; its ring is left of it.
  EXPECT_EQ(image.ids[size_t(24 * 64 + 32)], 0u) << "the hole";
  EXPECT_EQ(image.ids[size_t(24 * 64 + 32 - 9)], t) << "the ring";
}

TEST_P(ProgramPreparerTest, StraightLineTopologiesArePreparedAndNothingWithoutADriverCache) {
  {
    scene::Result<std::unique_ptr<ViewBackend>> made = create_gl_view_backend(GetParam());
    ASSERT_TRUE(made.ok()) << made.status().message();
    const scene::FlatScene demo = scene::flatten_scene(scene::make_demo_scene());
    ASSERT_EQ(codegen::choose_evaluation(demo), codegen::SceneEvaluation::kStraightLine);
    ASSERT_TRUE(testing::succeeded(made.value()->set_scene(demo)));
    EXPECT_TRUE(made.value()->prepares_off_thread(demo)) << "straight-line code compiles per topology";
  }
  // With Mesa's cache off a preparation would only compile twice: none is offered (GPU
  // drivers keep caches of their own).
  setenv("MESA_SHADER_CACHE_DISABLE", "true", 1);
  scene::Result<std::unique_ptr<ViewBackend>> made = create_gl_view_backend(GetParam());
  ASSERT_TRUE(made.ok()) << made.status().message();
  EXPECT_EQ(made.value()->prepares_off_thread(scene::flatten_scene(scene::make_demo_scene())),
            !made.value()->context_info().software);
}

INSTANTIATE_TEST_SUITE_P(Backends, ProgramPreparerTest, ::testing::ValuesIn(kBackends),
                         testing::backend_test_name);

}  // namespace
}  // namespace dfm::render
