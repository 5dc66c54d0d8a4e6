// Helpers shared by the tests that build scenes through the graph's edits.
#pragma once

#include <vector>

#include <gtest/gtest.h>

#include "scene/graph.h"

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

}  // namespace dfm::scene::test_util
