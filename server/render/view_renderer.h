// The frame a viewer sees (DESIGN.md "A frame"), one floor below the RPC layer: from a
// plain view request (the layout's cells with their cameras and view modes, the size,
// the overlays, the selection, the quality) and the scene snapshot to colour, ids, depth
// and the cell layout. Overlays (grid, manipulators, slice plane, axes), the selection
// outline and the lines between cells are drawn here; the outline on the GPU, from the id
// target. The server's render thread, dfm-render and the benchmarks all draw through this
// class, so they draw the same frame. Not thread-safe: the Renderer's thread only.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "render/renderer.h"
#include "scene/camera.h"
#include "scene/distance_slice.h"
#include "scene/flatten.h"
#include "scene/graph.h"
#include "scene/manipulator.h"
#include "scene/status.h"

namespace dfm::render {

// One layout cell: its rectangle in the image (rows from the top), camera and view mode.
struct ViewCell {
  int x = 0, y = 0, width = 0, height = 0;
  scene::Camera camera;
  ViewMode mode = ViewMode::kShaded;
};

// What is drawn over the ray-marched image of every cell.
struct ViewOverlays {
  bool grid = false;  // the ground grid (scene/overlay.h)
  bool axes = false;  // the orientation inset
  // The manipulator of `selected` (none when kNone or nothing is selected) and the
  // handles under the pointer and being dragged.
  scene::ManipulatorMode manipulator = scene::ManipulatorMode::kNone;
  scene::Handle hovered = scene::Handle::kNone;
  scene::Handle active = scene::Handle::kNone;
  std::optional<scene::SliceSpec> slice;  // the distance-analysis plane (§5.7)
};

struct ViewRequest {
  int width = 0, height = 0;
  std::vector<ViewCell> cells;  // at least one; rectangles inside width x height
  ViewOverlays overlays;
  uint32_t selected = 0;  // outlined (§5.6); 0 = none
  int supersample = 1;    // ViewOptions::supersample
  // The ray-marching passes of the whole image stop after this long (custom shaders);
  // 0 = no budget.
  double budget_ms = 0;
  // A tile of the image (Renderer's ViewOptions::region), width 0 = the whole image. Only
  // for one cell filling the image with no overlays and nothing selected (a still): the
  // ViewImage then holds the tile's pixels, and tiles put together equal the whole image.
  PixelRect region{};
};

struct ViewImage {
  int width = 0, height = 0;
  // Where these pixels lie in the whole image: (0, 0), or a tile's corner (region).
  int x0 = 0, y0 = 0;
  std::vector<uint8_t> rgba;   // width * height * 4, top row first
  std::vector<uint32_t> ids;   // object id per pixel, 0 = background
  std::vector<float> depth;    // window depth per pixel, 1 = background
  std::vector<ViewCell> cells;
  double render_ms = 0;        // the cells' ray-marching passes together
  bool abandoned = false;      // ran past budget_ms
  int abandoned_at_row = 0;
};

// What the pixel (x, y) of the whole image shows; a tile answers for its own pixels.
struct ViewHit {
  uint32_t node = 0;  // id target: 0 = background, scene::is_handle_id for handles
  glm::vec3 position{0.0f};  // world position of the surface there (node != 0)
  float depth = 1.0f;
  uint32_t cell = 0;
};
scene::Result<ViewHit> hit_at(const ViewImage& image, int x, int y);

// The cell rectangles must tile the request's image; false with a reason otherwise.
scene::Status check_request(const ViewRequest& request);

class ViewRenderer {
 public:
  explicit ViewRenderer(Renderer& renderer) : renderer_(renderer) {}

  // The snapshot frames show: the graph places manipulators, the flat scene gives the
  // slice plane's distances (CPU), `settings` the tracer's, `revision` keys the slice
  // cache. The Renderer must already hold `flat`'s program and parameters.
  void set_scene(std::shared_ptr<const scene::SceneGraph> scene,
                 std::shared_ptr<const scene::FlatScene> flat,
                 const scene::RenderSettings& settings, uint64_t revision);

  // Renders `request` into *out (its buffers are reused); fails with a reason.
  scene::Status render(const ViewRequest& request, ViewImage* out);

 private:
  std::vector<scene::OverlayDraw> build_overlays(const ViewOverlays& o, uint32_t selected,
                                                 const scene::Camera& camera, int width,
                                                 int height);

  Renderer& renderer_;
  std::shared_ptr<const scene::SceneGraph> scene_;
  std::shared_ptr<const scene::FlatScene> flat_;
  scene::RenderSettings settings_{};
  uint64_t revision_ = 0;
  // The slice plane's distances, kept while scene and plane stay.
  struct SliceCache {
    uint64_t revision = ~uint64_t(0);
    scene::SliceSpec spec;
    std::vector<float> distances;
  };
  SliceCache slice_cache_;
  Frame scratch_;  // reused across cells and frames
};

}  // namespace dfm::render
