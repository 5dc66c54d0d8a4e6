// Image assets for the scene tests (stb_image_write makes the PNG files), apart from
// scene_test_util.h so that the tests which include that one need no stb.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <stb_image_write.h>

#include "scene/graph.h"
#include "scene/image_asset.h"

namespace dfm::scene::test_util {

// Adds an image asset decoded from a small PNG (a pattern from `seed`) and returns its id.
inline AssetId must_add_image(SceneGraph& g, uint32_t seed, const std::string& name = "Picture") {
  const int w = 5 + int(seed % 7), h = 3 + int(seed % 5);
  std::vector<uint8_t> px(size_t(w) * h * 3);
  for (size_t i = 0; i < px.size(); ++i) px[i] = uint8_t((i * 37 + seed * 11) & 0xff);
  std::string png;
  stbi_write_png_to_func([](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size_t(size));
  }, &png, w, h, 3, px.data(), w * 3);
  Result<Asset> a = decode_image_asset(png, name);
  EXPECT_TRUE(a.ok()) << (a.ok() ? "" : a.status().message());
  if (!a.ok()) return kNoAsset;
  Result<AssetId> id = g.add_asset(a.value());
  EXPECT_TRUE(id.ok()) << (id.ok() ? "" : id.status().message());
  return id.ok() ? id.value() : kNoAsset;
}

}  // namespace dfm::scene::test_util
