#include "scene/assets.h"

#include <charconv>
#include <cmath>

namespace dfm::scene {
namespace {

std::string fmt(float v) {  // locale-independent shortest round trip, as graph.cpp
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

}  // namespace

const char* asset_kind_name(AssetKind kind) {
  switch (kind) {
    case AssetKind::kGrid: return "grid";
    case AssetKind::kImage: return "image";
  }
  return "?";
}

std::optional<AssetKind> parse_asset_kind(std::string_view name) {
  if (name == "grid") return AssetKind::kGrid;
  if (name == "image") return AssetKind::kImage;
  return std::nullopt;
}

std::string describe_asset(const Asset& asset) {
  return std::string(asset_kind_name(asset.kind)) + " asset " + std::to_string(asset.id) + " '" +
         asset.name + "'";
}

Status validate_asset(const Asset& asset) {
  if (asset.kind != AssetKind::kGrid && asset.kind != AssetKind::kImage)
    return Status::invalid("unknown asset kind " + std::to_string(uint32_t(asset.kind)));
  const std::string who = describe_asset(asset);
  if (asset.name.empty() || asset.name.size() > kMaxAssetNameLength)
    return Status::invalid(who + ": names are 1 to " + std::to_string(kMaxAssetNameLength) + " bytes");
  for (unsigned char ch : asset.name)
    if (ch < 0x20 || ch == 0x7f) return Status::invalid(who + ": name contains a control character");
  if (asset.kind == AssetKind::kImage) {
    if (!asset.encoded || !asset.image || !asset.image->valid())
      return Status::invalid(who + " holds no decoded image");
    if (asset.encoded->size() > kMaxImageFileBytes)
      return Status::invalid(who + ": image files are at most " + std::to_string(kMaxImageFileBytes >> 20) + " MiB");
    if (asset.width < 1 || asset.height < 1 || asset.width > kMaxImageSide || asset.height > kMaxImageSide)
      return Status::invalid(who + ": images are 1 to " + std::to_string(kMaxImageSide) + " pixels on a side");
    return {};
  }
  if (!asset.grid) return Status::invalid(who + " holds no grid");
  const sdf::DistanceGrid& g = *asset.grid;
  const glm::ivec3 n = g.size;
  const std::string sides = std::to_string(n.x) + " x " + std::to_string(n.y) + " x " + std::to_string(n.z);
  if (n.x < 2 || n.y < 2 || n.z < 2)
    return Status::invalid(who + ": a grid needs at least 2 samples per axis, got " + sides);
  if (n.x > kMaxGridSide || n.y > kMaxGridSide || n.z > kMaxGridSide)
    return Status::invalid(who + ": a grid has at most " + std::to_string(kMaxGridSide) +
                           " samples per axis, got " + sides);
  const size_t samples = size_t(n.x) * size_t(n.y) * size_t(n.z);
  if (samples > kMaxGridSamples)
    return Status::invalid(who + ": a grid holds at most " + std::to_string(kMaxGridSamples) +
                           " samples (512^3), got " + sides);
  if (g.values.size() != samples)
    return Status::invalid(who + ": " + sides + " needs " + std::to_string(samples) + " samples, got " +
                           std::to_string(g.values.size()));
  if (!std::isfinite(g.spacing) || g.spacing < kMinGridSpacing || g.spacing > kMaxGridSpacing)
    return Status::invalid(who + ": spacing must be in [" + fmt(kMinGridSpacing) + ", " +
                           fmt(kMaxGridSpacing) + "], got " + fmt(g.spacing));
  for (int c = 0; c < 3; ++c) {
    const float lo = g.origin[c], hi = g.box_max()[c];
    if (!std::isfinite(lo) || !std::isfinite(hi) || std::fabs(lo) > kMaxGridCoordinate ||
        std::fabs(hi) > kMaxGridCoordinate)
      return Status::invalid(who + ": the grid's box must lie within +-" + fmt(kMaxGridCoordinate));
  }
  if (!g.valid()) return Status::invalid(who + ": the grid is malformed");  // the struct's own rule
  for (size_t i = 0; i < samples; ++i)
    if (!std::isfinite(g.values[i]))
      return Status::invalid(who + ": sample " + std::to_string(i) + " is " +
                             (std::isnan(g.values[i]) ? "NaN" : "infinite"));
  return {};
}

}  // namespace dfm::scene
