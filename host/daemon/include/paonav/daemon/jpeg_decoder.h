#pragma once
// Decodes the tracker's JPEG frames to GRAY8 with TurboJPEG into a buffer
// reused from frame to frame (no allocation per frame once warm).

#include <cstdint>
#include <string_view>
#include <vector>

#include "paonav/common/result.h"

namespace paonav::daemon {

struct GrayImage {
  std::vector<uint8_t> pixels;
  int width = 0;
  int height = 0;
  int stride = 0;
};

class JpegDecoder {
 public:
  JpegDecoder();
  ~JpegDecoder();
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;

  struct Size {
    int width = 0;
    int height = 0;
  };
  // The image size from the headers, without decoding any scan. Only
  // sequential Huffman JPEGs (SOF0/SOF1, what TurboJPEG and the tracker
  // write) are accepted: a progressive or arithmetic-coded one can carry any
  // number of scans, each a full pass over the image (libjpeg-turbo 2.1 has
  // no scan limit), so a small message could cost seconds of decoding.
  Result<Size> inspect(std::string_view jpeg) const;

  // Decodes into out (stride = width). Refuses what inspect refuses, and
  // images larger than maxPixels before allocating, so a hostile header
  // cannot exhaust memory.
  Status decode(std::string_view jpeg, GrayImage* out, int64_t maxPixels = 4096LL * 4096LL);

 private:
  void* handle_ = nullptr;  // tjhandle
};

}  // namespace paonav::daemon
