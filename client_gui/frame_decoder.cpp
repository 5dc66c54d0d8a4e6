#include "frame_decoder.h"

#include <stb_image.h>
#include <turbojpeg.h>

namespace dfm::gui {

FrameDecoder::FrameDecoder() : jpeg_(tjInitDecompress()) {}

FrameDecoder::~FrameDecoder() {
  if (jpeg_) tjDestroy(static_cast<tjhandle>(jpeg_));
}

bool FrameDecoder::decode(const v1::Frame& frame, DecodedFrame* out, std::string* error) {
  out->meta = frame;
  out->meta.clear_data();
  const std::string& data = frame.data();
  switch (frame.encoding()) {
    case v1::ENCODING_JPEG: {
      if (!jpeg_) {
        *error = "turbojpeg: tjInitDecompress failed";
        return false;
      }
      auto* handle = static_cast<tjhandle>(jpeg_);
      auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
      int w = 0, h = 0, subsampling = 0, colorspace = 0;
      if (tjDecompressHeader3(handle, bytes, static_cast<unsigned long>(data.size()), &w, &h,
                              &subsampling, &colorspace) != 0) {
        *error = std::string("JPEG header: ") + tjGetErrorStr2(handle);
        return false;
      }
      out->rgb.resize(size_t(w) * size_t(h) * 3);
      if (tjDecompress2(handle, bytes, static_cast<unsigned long>(data.size()), out->rgb.data(),
                        w, 0, h, TJPF_RGB, TJFLAG_FASTDCT) != 0) {
        *error = std::string("JPEG: ") + tjGetErrorStr2(handle);
        return false;
      }
      out->width = w;
      out->height = h;
      break;
    }
    case v1::ENCODING_PNG: {
      int w = 0, h = 0, channels = 0;
      unsigned char* pixels =
          stbi_load_from_memory(reinterpret_cast<const stbi_uc*>(data.data()), int(data.size()),
                                &w, &h, &channels, 3);
      if (!pixels) {
        *error = std::string("PNG: ") + stbi_failure_reason();
        return false;
      }
      out->rgb.assign(pixels, pixels + size_t(w) * size_t(h) * 3);
      stbi_image_free(pixels);
      out->width = w;
      out->height = h;
      break;
    }
    case v1::ENCODING_RAW_RGB: {
      const size_t expected = size_t(frame.width()) * size_t(frame.height()) * 3;
      if (data.size() != expected) {
        *error = "raw frame of " + std::to_string(data.size()) + " bytes, expected " +
                 std::to_string(expected);
        return false;
      }
      out->rgb.assign(data.begin(), data.end());
      out->width = int(frame.width());
      out->height = int(frame.height());
      break;
    }
    default:
      *error = "unknown frame encoding " + std::to_string(int(frame.encoding()));
      return false;
  }
  if (out->width != int(frame.width()) || out->height != int(frame.height())) {
    *error = "frame header says " + std::to_string(frame.width()) + "x" +
             std::to_string(frame.height()) + ", image is " + std::to_string(out->width) + "x" +
             std::to_string(out->height);
    return false;
  }
  return true;
}

}  // namespace dfm::gui
