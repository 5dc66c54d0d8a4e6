#include "render/view_renderer.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "scene/overlay.h"
#include "sdf/evaluator.h"

namespace dfm::render {

using scene::Result;
using scene::Status;

namespace {

using Clock = std::chrono::steady_clock;

// The grey of the lines between the cells of dual and quad layouts.
constexpr uint8_t kCellLineGrey = 40;

}  // namespace

Status check_request(const ViewRequest& r) {
  if (r.width < 1 || r.height < 1 || r.width > kMaxFrameSide || r.height > kMaxFrameSide) {
    return Status::invalid("image size " + std::to_string(r.width) + "x" +
                           std::to_string(r.height) + " is outside [1, " +
                           std::to_string(kMaxFrameSide) + "]");
  }
  if (r.cells.empty()) return Status::invalid("a view needs at least one cell");
  if (r.region.width > 0) {
    const ViewOverlays& o = r.overlays;
    const bool plain = !o.grid && !o.axes && o.manipulator == scene::ManipulatorMode::kNone &&
                       !o.slice && r.selected == 0;
    if (r.cells.size() != 1 || r.cells[0].x != 0 || r.cells[0].y != 0 ||
        r.cells[0].width != r.width || r.cells[0].height != r.height || !plain) {
      return Status::invalid("a tile is drawn only of one cell filling the image, with no "
                             "overlays and nothing selected");
    }
  }
  for (size_t i = 0; i < r.cells.size(); ++i) {
    const ViewCell& c = r.cells[i];
    if (c.width < 1 || c.height < 1 || c.x < 0 || c.y < 0 || c.x + c.width > r.width ||
        c.y + c.height > r.height) {
      return Status::invalid("cell " + std::to_string(i) + " (" + std::to_string(c.x) + ", " +
                             std::to_string(c.y) + ", " + std::to_string(c.width) + "x" +
                             std::to_string(c.height) + ") is not inside the " +
                             std::to_string(r.width) + "x" + std::to_string(r.height) +
                             " image");
    }
  }
  return Status();
}

Result<ViewHit> hit_at(const ViewImage& image, int x, int y) {
  const int tx = x - image.x0, ty = y - image.y0;
  if (tx < 0 || ty < 0 || tx >= image.width || ty >= image.height) {
    return Status::invalid("pixel (" + std::to_string(x) + ", " + std::to_string(y) +
                           ") is outside the " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " image");
  }
  ViewHit r;
  const size_t i = size_t(ty) * size_t(image.width) + size_t(tx);
  r.node = image.ids[i];
  r.depth = image.depth[i];
  for (size_t k = 0; k < image.cells.size(); ++k) {
    const ViewCell& cell = image.cells[k];
    if (x < cell.x || y < cell.y || x >= cell.x + cell.width || y >= cell.y + cell.height) continue;
    r.cell = uint32_t(k);
    if (r.node != 0) {
      const scene::Camera& cam = cell.camera;
      const scene::Ray ray = scene::pixel_ray(cam, float(x - cell.x), float(y - cell.y),
                                              cell.width, cell.height);
      const float z = scene::depth_from_window(cam, r.depth);
      const float along = glm::dot(ray.direction, scene::camera_basis(cam).forward);
      r.position = ray.origin + ray.direction * (z / along);
    }
    break;
  }
  return r;
}

void ViewRenderer::set_scene(std::shared_ptr<const scene::SceneGraph> scene,
                             std::shared_ptr<const scene::FlatScene> flat,
                             const scene::RenderSettings& settings, uint64_t revision) {
  scene_ = std::move(scene);
  flat_ = std::move(flat);
  settings_ = settings;
  revision_ = revision;
}

std::vector<scene::OverlayDraw> ViewRenderer::build_overlays(const ViewOverlays& o,
                                                             uint32_t selected,
                                                             const scene::Camera& camera,
                                                             int width, int height) {
  std::vector<scene::OverlayDraw> draws;
  if (o.grid) draws.push_back(scene::build_grid(camera, width, height));
  if (o.manipulator != scene::ManipulatorMode::kNone && selected && scene_ &&
      scene_->find(selected)) {
    scene::ManipulatorLook look;
    look.mode = o.manipulator;
    const std::optional<scene::NodeId> edited = scene::manipulated_node(*scene_, selected, o.manipulator);
    look.center = scene::manipulator_center(*scene_, edited ? *edited : selected);
    look.hovered = o.hovered;
    look.active = o.active;
    for (scene::OverlayDraw& d : scene::build_manipulator(look, camera, width, height)) {
      draws.push_back(std::move(d));
    }
  }
  if (o.slice && flat_) {
    const scene::SliceSpec& spec = *o.slice;
    SliceCache& cache = slice_cache_;
    const bool same = cache.revision == revision_ && cache.spec.origin == spec.origin &&
                      cache.spec.u == spec.u && cache.spec.v == spec.v &&
                      cache.spec.width == spec.width && cache.spec.height == spec.height;
    if (!same) {
      const std::vector<glm::vec3> points = scene::slice_vertex_points(spec);
      cache.distances.resize(points.size());
      sdf::evaluate_distances(flat_->program, points.data(), points.size(),
                              cache.distances.data(), nullptr);
      cache.revision = revision_;
      cache.spec = spec;
    }
    draws.push_back(scene::build_slice_overlay(spec, cache.distances, camera, width, height));
  }
  if (o.axes) draws.push_back(scene::build_axes_inset(camera, width, height));
  return draws;
}

Status ViewRenderer::render(const ViewRequest& request, ViewImage* out) {
  if (Status s = check_request(request); !s.ok()) return s;
  const int width = request.width, height = request.height;
  const bool tile = request.region.width > 0;
  out->width = tile ? request.region.width : width;
  out->height = tile ? request.region.height : height;
  out->x0 = tile ? request.region.x : 0;
  out->y0 = tile ? request.region.y : 0;
  out->cells = request.cells;
  out->render_ms = 0;
  out->abandoned = false;
  out->abandoned_at_row = 0;
  // A budget covers the whole image: each cell gets what is left of it.
  const auto start = Clock::now();
  auto budget_left = [&] {
    if (request.budget_ms <= 0) return 0.0;
    const double spent = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    return std::max(0.001, request.budget_ms - spent);
  };
  const bool whole = request.cells.size() == 1 && request.cells[0].width == width &&
                     request.cells[0].height == height;
  if (!whole) {
    out->rgba.assign(size_t(width) * size_t(height) * 4, 0);
    out->ids.assign(size_t(width) * size_t(height), 0);
    out->depth.assign(size_t(width) * size_t(height), 1.0f);
  }
  for (size_t i = 0; i < request.cells.size() && !out->abandoned; ++i) {
    const ViewCell& r = request.cells[i];
    const std::vector<scene::OverlayDraw> draws =
        build_overlays(request.overlays, request.selected, r.camera, r.width, r.height);
    ViewOptions view;
    view.mode = r.mode;
    view.supersample = request.supersample;
    view.outline = request.selected;
    view.region = request.region;
    renderer_.set_frame_budget_ms(budget_left());
    Frame& frame = scratch_;
    if (Status drawn = renderer_.render(r.camera, settings_, r.width, r.height, &frame, &draws, view);
        !drawn.ok()) {
      return drawn;
    }
    out->render_ms += frame.render_ms;
    if (frame.abandoned) {
      out->abandoned = true;
      out->abandoned_at_row = r.y + frame.abandoned_at_row;
    }
    if (whole) {  // the common case: the cell's frame is the image
      std::swap(out->rgba, frame.rgba);
      std::swap(out->ids, frame.ids);
      std::swap(out->depth, frame.depth);
      break;
    }
    for (int y = 0; y < r.height; ++y) {
      const size_t src = size_t(y) * size_t(r.width);
      const size_t dst = size_t(r.y + y) * size_t(width) + size_t(r.x);
      std::copy_n(frame.rgba.begin() + long(src * 4), size_t(r.width) * 4,
                  out->rgba.begin() + long(dst * 4));
      std::copy_n(frame.ids.begin() + long(src), size_t(r.width), out->ids.begin() + long(dst));
      std::copy_n(frame.depth.begin() + long(src), size_t(r.width),
                  out->depth.begin() + long(dst));
    }
  }
  renderer_.set_frame_budget_ms(0);
  if (!whole) {  // thin dark lines between the cells
    auto darken = [&](int x, int y) {
      uint8_t* p = &out->rgba[(size_t(y) * size_t(width) + size_t(x)) * 4];
      p[0] = p[1] = p[2] = kCellLineGrey;
    };
    for (const ViewCell& r : request.cells) {
      if (r.x > 0) for (int y = r.y; y < r.y + r.height; ++y) darken(r.x, y);
      if (r.y > 0) for (int x = r.x; x < r.x + r.width; ++x) darken(x, r.y);
    }
  }
  return {};
}

}  // namespace dfm::render
