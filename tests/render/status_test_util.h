// gtest glue for scene::Status and scene::Result (the render layer's errors):
// ASSERT_TRUE(succeeded(r->set_scene(flat))) fails printing the Status's message (for a
// compile failure, the compiler's log).
#pragma once

#include <gtest/gtest.h>

#include "scene/status.h"

namespace dfm::render::testing {

inline ::testing::AssertionResult succeeded(const scene::Status& status) {
  if (status.ok()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << status.message();
}

template <typename T>
::testing::AssertionResult succeeded(const scene::Result<T>& result) {
  return succeeded(result.status());
}

}  // namespace dfm::render::testing
