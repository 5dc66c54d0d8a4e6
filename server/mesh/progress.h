// Progress reporting and cancellation shared by the long-running operations of the mesh
// layer (export, import, grid sampling).
#pragma once

#include <atomic>
#include <functional>
#include <string>

namespace dfm::mesh {

// Called with the overall fraction done in [0, 1] (non-decreasing) and the name of the
// current stage ("sampling", "meshing", "checking", ...). Always called on the thread that
// started the operation, never from a worker, so it may touch caller state freely.
using ProgressFn = std::function<void(float fraction, const std::string& stage)>;

// A cancel flag that may be null; set from any thread, polled by the operation.
inline bool cancelled(const std::atomic<bool>* cancel) {
  return cancel != nullptr && cancel->load(std::memory_order_relaxed);
}

}  // namespace dfm::mesh
