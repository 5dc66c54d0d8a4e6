// Scene assets: large immutable data that nodes refer to by id rather than hold — the
// sampled distance grids of §3.9 / §5.11.1 now, colour and displacement images of §5.9
// later. The scene graph keeps them in a map beside its nodes (graph.h); a node names one
// through an integer parameter (distance_grid's `grid`).
//
// The data is shared and immutable (shared_ptr<const ...>): copying a graph (a snapshot
// for the renderer) or keeping an asset in an undo step copies pointers, never samples;
// and the renderer recognizes
// an unchanged grid by pointer identity and does not upload it again.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "scene/status.h"
#include "sdf/distance_grid.h"
#include "sdf/texture_image.h"

namespace dfm::scene {

// Stable for an asset's lifetime and across save/load, never handed out twice in a
// scene's life (undo and loads included); 0 = none.
using AssetId = uint32_t;
constexpr AssetId kNoAsset = 0;
// Nodes hold asset ids in float parameters (every parameter is float, catalogue.h), which
// store integers exactly up to 2^24: ids stop there.
constexpr AssetId kMaxAssetId = 1u << 24;

// What an asset holds. The numbers are what saved files mean (by name, "grid"); append new
// kinds, never renumber.
enum class AssetKind : uint32_t {
  kGrid = 1,   // a sdf::DistanceGrid
  kImage = 2,  // a PNG or JPEG file and its texture layer (§5.9.2, §5.9.3; image_asset.h)
};

const char* asset_kind_name(AssetKind kind);  // "grid"; "?" for an unknown value
std::optional<AssetKind> parse_asset_kind(std::string_view name);

struct Asset {
  AssetId id = kNoAsset;  // assigned by SceneGraph::add_asset (what is passed in is ignored)
  std::string name;       // 1 to kMaxAssetNameLength bytes, no control characters
  AssetKind kind = AssetKind::kGrid;
  std::shared_ptr<const sdf::DistanceGrid> grid;  // kGrid: the samples; null otherwise
  // kImage: the file as uploaded (what scene files keep), its format ("png", "jpeg") and
  // size in pixels, and the texture layer decoded from it. Null otherwise.
  std::shared_ptr<const std::string> encoded;
  std::string format;
  int width = 0, height = 0;
  std::shared_ptr<const sdf::TextureImage> image;

  size_t byte_size() const {
    return (grid ? grid->byte_size() : 0) + (encoded ? encoded->size() : 0) +
           (image ? image->byte_size() : 0);
  }
};

// Limits, so that one request cannot exhaust the server (and the GPU atlas, which holds
// every grid a scene uses, render/grid_textures.h):
constexpr size_t kMaxAssetNameLength = 128;      // bytes, as node names
constexpr int kMaxGridSide = 1024;               // samples along any one axis
constexpr size_t kMaxGridSamples = size_t(512) * 512 * 512;  // per grid: 512 MiB of float32
constexpr size_t kMaxAssetBytes = size_t(1) << 30;           // all assets of a scene: 1 GiB
// Images (§5.9.2): the file at most 8 MiB, at most 4096 pixels on a side, at most 64 per
// scene (each is a 4 MiB layer of the renderer's texture array).
constexpr size_t kMaxImageFileBytes = size_t(8) << 20;
constexpr int kMaxImageSide = 4096;
constexpr size_t kMaxImages = 64;
// The box of a grid stays in the range of positions and lengths nodes accept.
constexpr float kMaxGridCoordinate = 1.0e6f;
constexpr float kMinGridSpacing = 1.0e-4f;
constexpr float kMaxGridSpacing = 1.0e4f;

// Checks one asset on its own (not its id, nor the scene-wide byte limit): a known kind
// with its data, a valid name, and for a grid: valid() (every side >= 2, as many samples
// as the sides say), sides <= kMaxGridSide, samples <= kMaxGridSamples, origin, spacing and
// box within range, every sample finite. Errors name the asset and the rule.
Status validate_asset(const Asset& asset);

std::string describe_asset(const Asset& asset);  // "grid asset 3 'Bunny'"

}  // namespace dfm::scene
