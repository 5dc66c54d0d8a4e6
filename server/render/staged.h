// A GPU resource staged beside the one in use (the grid atlas, grid_textures.h; the image
// array, image_textures.h): a new program's resource is made without touching the one the
// current program samples, and takes over only when the new program does (commit), or is
// dropped when it fails to link (discard). Render thread only.
#pragma once

#include <functional>
#include <utility>

namespace dfm::render {

template <typename T>
class Staged {
 public:
  explicit Staged(std::function<void(T&)> drop) : drop_(std::move(drop)) {}
  Staged(const Staged&) = delete;
  Staged& operator=(const Staged&) = delete;

  // Nothing to make when `serves(current())`; otherwise `make(&next)` builds the next one
  // (false: it failed, nothing is staged). A stage never committed is superseded.
  template <typename Serves, typename Make>
  bool stage(Serves serves, Make make) {
    discard();
    if (serves(current_)) {
      pending_ = false;  // commit() keeps what is in use
      return true;
    }
    T next;
    if (!make(&next)) return false;
    staged_ = std::move(next);
    pending_ = true;
    return true;
  }
  void commit() {
    if (!pending_) return;
    drop_(current_);
    current_ = std::move(staged_);
    staged_ = T{};
    pending_ = false;
  }
  void discard() {
    if (pending_) drop_(staged_);
    pending_ = false;
  }
  void release() {
    discard();
    drop_(current_);
  }
  const T& current() const { return current_; }

 private:
  std::function<void(T&)> drop_;
  T current_{};
  T staged_{};
  bool pending_ = false;
};

}  // namespace dfm::render
