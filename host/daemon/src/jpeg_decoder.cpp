#include "paonav/daemon/jpeg_decoder.h"

#include <turbojpeg.h>

#include <cstdio>
#include <string>

namespace paonav::daemon {

JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {}

JpegDecoder::~JpegDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

namespace {

// The frame type marker (SOFn) of a JPEG: the segments from SOI up to the
// first SOFn walked by their lengths, none decoded. 0 when there is none.
int frameType(std::string_view jpeg) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(jpeg[i]); };
  if (jpeg.size() < 4 || byte(0) != 0xFF || byte(1) != 0xD8) return 0;
  size_t i = 2;
  while (i + 4 <= jpeg.size()) {
    if (byte(i) != 0xFF) return 0;
    const int marker = byte(i + 1);
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    // SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC).
    if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) return marker;
    if (marker == 0xDA || marker == 0xD9) return 0;  // a scan or the end before any frame header
    const size_t length = (static_cast<size_t>(byte(i + 2)) << 8) | byte(i + 3);
    if (length < 2) return 0;
    i += 2 + length;
  }
  return 0;
}

}  // namespace

Result<JpegDecoder::Size> JpegDecoder::inspect(std::string_view jpeg) const {
  if (!handle_) return Error(ErrorCode::kInternal, "TurboJPEG decompressor could not be created");
  const int type = frameType(jpeg);
  if (type == 0) return Error(ErrorCode::kCorrupt, "JPEG header: no frame header (SOFn) before the first scan");
  if (type != 0xC0 && type != 0xC1) {
    char hex[8];
    std::snprintf(hex, sizeof(hex), "%02X", type);
    return Error(ErrorCode::kInvalidArgument, std::string("JPEG of frame type SOF 0x") + hex +
                                                  " (progressive, lossless or arithmetic-coded) refused: only "
                                                  "sequential Huffman JPEGs (SOF0/SOF1) are decoded");
  }
  auto* h = static_cast<tjhandle>(handle_);
  int w = 0, h2 = 0, subsamp = 0, colorspace = 0;
  if (tjDecompressHeader3(h, reinterpret_cast<const unsigned char*>(jpeg.data()), static_cast<unsigned long>(jpeg.size()),
                          &w, &h2, &subsamp, &colorspace) != 0)
    return Error(ErrorCode::kCorrupt, std::string("JPEG header: ") + tjGetErrorStr2(h));
  return Size{w, h2};
}

Status JpegDecoder::decode(std::string_view jpeg, GrayImage* out, int64_t maxPixels) {
  auto info = inspect(jpeg);
  if (!info.ok()) return info.error();
  auto* h = static_cast<tjhandle>(handle_);
  auto* src = reinterpret_cast<const unsigned char*>(jpeg.data());
  const auto size = static_cast<unsigned long>(jpeg.size());
  const int w = info->width, h2 = info->height;
  if (w <= 0 || h2 <= 0 || static_cast<int64_t>(w) * h2 > maxPixels)
    return Error(ErrorCode::kOutOfRange, "JPEG of " + std::to_string(w) + "x" + std::to_string(h2) + " is too large");
  out->pixels.resize(static_cast<size_t>(w) * static_cast<size_t>(h2));
  if (tjDecompress2(h, src, size, out->pixels.data(), w, w, h2, TJPF_GRAY, TJFLAG_FASTDCT) != 0)
    return Error(ErrorCode::kCorrupt, std::string("JPEG data: ") + tjGetErrorStr2(h));
  out->width = w;
  out->height = h2;
  out->stride = w;
  return okStatus();
}

}  // namespace paonav::daemon
