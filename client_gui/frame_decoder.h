// Decoding of streamed frames (JPEG through libturbojpeg, PNG through stb_image, raw RGB)
// on the reader thread, so the UI thread only uploads pixels.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dfm.pb.h"

namespace dfm::gui {

struct DecodedFrame {
  v1::Frame meta;             // every field but `data`
  int width = 0;              // of `rgb` (smaller than the viewer while interacting)
  int height = 0;
  std::vector<uint8_t> rgb;   // rows top to bottom, 3 bytes a pixel
};

// One decoder per thread: it keeps a turbojpeg handle.
class FrameDecoder {
 public:
  FrameDecoder();
  ~FrameDecoder();
  FrameDecoder(const FrameDecoder&) = delete;
  FrameDecoder& operator=(const FrameDecoder&) = delete;

  // False with the reason for a frame that does not decode or whose size disagrees with
  // its header.
  bool decode(const v1::Frame& frame, DecodedFrame* out, std::string* error);

 private:
  void* jpeg_ = nullptr;  // tjhandle
};

}  // namespace dfm::gui
