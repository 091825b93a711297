#include "paonav/tracker/encoder.h"

#include <turbojpeg.h>

#include <cstring>

namespace paonav::tracker {
namespace {
constexpr int kMaxSide = 16384;
}

Result<Encoding> parseEncoding(const std::string& text) {
  if (text == "raw" || text == "gray8") return Encoding::kRaw;
  if (text == "jpeg") return Encoding::kJpeg;
  return Error(ErrorCode::kInvalidArgument, "unknown encoding '" + text + "' (expected jpeg or raw)");
}

const char* encodingName(Encoding e) { return e == Encoding::kJpeg ? "jpeg" : "raw"; }

Status validateGray(const GrayView& image) {
  if (image.data == nullptr) return Error(ErrorCode::kInvalidArgument, "image has no data");
  if (image.width < 1 || image.height < 1 || image.width > kMaxSide || image.height > kMaxSide)
    return Error(ErrorCode::kOutOfRange, "image size " + std::to_string(image.width) + "x" +
                                             std::to_string(image.height) + " is outside 1..16384");
  if (image.stride < image.width)
    return Error(ErrorCode::kInvalidArgument, "stride " + std::to_string(image.stride) + " is less than width " +
                                                  std::to_string(image.width));
  return okStatus();
}

Status encodeRaw(const GrayView& image, std::string* out) {
  PAONAV_TRY(validateGray(image));
  out->resize(static_cast<size_t>(image.width) * image.height);
  if (image.stride == image.width) {
    std::memcpy(out->data(), image.data, out->size());
    return okStatus();
  }
  for (int y = 0; y < image.height; ++y)
    std::memcpy(out->data() + static_cast<size_t>(y) * image.width,
                image.data + static_cast<size_t>(y) * image.stride, static_cast<size_t>(image.width));
  return okStatus();
}

Result<JpegEncoder> JpegEncoder::create() {
  tjhandle h = tjInitCompress();
  if (h == nullptr) return Error(ErrorCode::kInternal, std::string("tjInitCompress failed: ") + tjGetErrorStr());
  return JpegEncoder(h);
}

JpegEncoder& JpegEncoder::operator=(JpegEncoder&& o) noexcept {
  if (this != &o) {
    if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
    handle_ = o.handle_;
    o.handle_ = nullptr;
  }
  return *this;
}

JpegEncoder::~JpegEncoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

Status JpegEncoder::encode(const GrayView& image, int quality, std::string* out) {
  PAONAV_TRY(validateGray(image));
  if (quality < 1 || quality > 100)
    return Error(ErrorCode::kOutOfRange, "JPEG quality " + std::to_string(quality) + " is outside 1..100");
  if (!handle_) return Error(ErrorCode::kPrecondition, "JPEG encoder was moved from");
  // Compress straight into the output string, sized for the worst case, so
  // there is no copy and no TurboJPEG-owned buffer to free.
  const unsigned long bound = tjBufSize(image.width, image.height, TJSAMP_GRAY);
  out->resize(bound);
  auto* dst = reinterpret_cast<unsigned char*>(out->data());
  unsigned long size = bound;
  const int flags = TJFLAG_NOREALLOC;
  if (tjCompress2(static_cast<tjhandle>(handle_), image.data, image.width, image.stride, image.height, TJPF_GRAY,
                  &dst, &size, TJSAMP_GRAY, quality, flags) != 0)
    return Error(ErrorCode::kInternal,
                 std::string("tjCompress2 failed: ") + tjGetErrorStr2(static_cast<tjhandle>(handle_)));
  out->resize(size);
  return okStatus();
}

Status decodeJpegGray(const std::string& jpeg, std::string* pixels, int* width, int* height) {
  tjhandle h = tjInitDecompress();
  if (!h) return Error(ErrorCode::kInternal, "tjInitDecompress failed");
  struct Guard {
    tjhandle h;
    ~Guard() { tjDestroy(h); }
  } guard{h};
  int w = 0, ht = 0, sub = 0, cs = 0;
  const auto* src = reinterpret_cast<const unsigned char*>(jpeg.data());
  if (tjDecompressHeader3(h, src, jpeg.size(), &w, &ht, &sub, &cs) != 0)
    return Error(ErrorCode::kCorrupt, std::string("not a JPEG: ") + tjGetErrorStr2(h));
  pixels->resize(static_cast<size_t>(w) * ht);
  if (tjDecompress2(h, src, jpeg.size(), reinterpret_cast<unsigned char*>(pixels->data()), w, w, ht, TJPF_GRAY,
                    0) != 0)
    return Error(ErrorCode::kCorrupt, std::string("JPEG decode failed: ") + tjGetErrorStr2(h));
  *width = w;
  *height = ht;
  return okStatus();
}

}  // namespace paonav::tracker
