// Helpers shared by the tests that build scenes through the graph's edits.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "scene/flatten.h"
#include "scene/graph.h"
#include "sdf/distance_grid.h"
#include "sdf/evaluator.h"

namespace dfm::scene::test_util {


// Adds a node that the test expects to be accepted; a rejection fails the test with the
// graph's message and returns kNoNode.
inline NodeId must_add(SceneGraph& g, NodeKind kind, ParamList params = {},
                       std::vector<NodeId> adopt = {}, NodeId parent = kNoNode) {
  AddNodeRequest r;
  r.kind = kind;
  r.parent = parent;
  r.params = std::move(params);
  r.adopt = std::move(adopt);
  Result<NodeId> id = g.add_node(r);
  EXPECT_TRUE(id.ok()) << (id.ok() ? "" : id.status().message());
  return id.ok() ? id.value() : kNoNode;
}

// The field of `analytic` (its whole distance field, evaluated by the CPU evaluator)
// sampled on a grid of `size` samples from `origin`, `spacing` apart: a sampled field
// whose exact counterpart is known, as the mesh importer would make one.
inline std::shared_ptr<const sdf::DistanceGrid> sample_scene(const SceneGraph& analytic, glm::vec3 origin,
                                                            float spacing, glm::ivec3 size) {
  auto grid = std::make_shared<sdf::DistanceGrid>();
  grid->size = size;
  grid->origin = origin;
  grid->spacing = spacing;
  std::vector<glm::vec3> points;
  points.reserve(size_t(size.x) * size_t(size.y) * size_t(size.z));
  for (int z = 0; z < size.z; ++z)
    for (int y = 0; y < size.y; ++y)
      for (int x = 0; x < size.x; ++x) points.push_back(origin + glm::vec3(x, y, z) * spacing);
  grid->values.resize(points.size());
  const FlatScene flat = flatten_scene(analytic);
  sdf::evaluate_distances(flat.program, points.data(), points.size(), grid->values.data(), nullptr);
  return grid;
}

// Adds a grid asset the test expects to be accepted (kNoAsset on failure, which fails).
inline AssetId must_add_grid(SceneGraph& g, std::shared_ptr<const sdf::DistanceGrid> grid,
                             std::string name = {}) {
  Asset a;
  a.name = std::move(name);
  a.kind = AssetKind::kGrid;
  a.grid = std::move(grid);
  Result<AssetId> id = g.add_asset(std::move(a));
  EXPECT_TRUE(id.ok()) << (id.ok() ? "" : id.status().message());
  return id.ok() ? id.value() : kNoAsset;
}

}  // namespace dfm::scene::test_util
