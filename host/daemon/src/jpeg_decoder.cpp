#include "paonav/daemon/jpeg_decoder.h"

#include <turbojpeg.h>

#include <string>

namespace paonav::daemon {

JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {}

JpegDecoder::~JpegDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

Status JpegDecoder::decode(std::string_view jpeg, GrayImage* out, int64_t maxPixels) {
  if (!handle_) return Error(ErrorCode::kInternal, "TurboJPEG decompressor could not be created");
  auto* h = static_cast<tjhandle>(handle_);
  auto* src = reinterpret_cast<const unsigned char*>(jpeg.data());
  const auto size = static_cast<unsigned long>(jpeg.size());
  int w = 0, h2 = 0, subsamp = 0, colorspace = 0;
  if (tjDecompressHeader3(h, src, size, &w, &h2, &subsamp, &colorspace) != 0)
    return Error(ErrorCode::kCorrupt, std::string("JPEG header: ") + tjGetErrorStr2(h));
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
