#pragma once
// Frame encoding for the wire: raw GRAY8 (validated, packed rows) or
// baseline grayscale JPEG through TurboJPEG (libjpeg-turbo).

#include <cstdint>
#include <string>

#include "paonav/common/result.h"
#include "paonav/v1/frame.pb.h"

namespace paonav::tracker {

enum class Encoding { kRaw, kJpeg };
Result<Encoding> parseEncoding(const std::string& text);  // "raw" | "jpeg"
const char* encodingName(Encoding e);

// Default JPEG quality, chosen with paonav-bench (encode/jpeg): over the default
// scenario at 1280x720 with nominal sensor noise a frame is 47 kB on average
// (22.5 Mbit/s at 60 fps, 23.7 at the largest frame) and encodes in ~1.6 ms
// of CPU; 70 already crosses 25 Mbit/s. Noise, not the marker, drives the
// size. Corners still detect within 0.3 px after it (tests/tracker).
inline constexpr int kDefaultJpegQuality = 65;

// A view of a GRAY8 image: rows of `stride` bytes, `width` used.
struct GrayView {
  const uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride = 0;
};

// Checks pointer, 1..16384 sizes and stride >= width.
Status validateGray(const GrayView& image);

// Copies the image as packed GRAY8 (stride = width) into *out.
Status encodeRaw(const GrayView& image, std::string* out);

// RAII TurboJPEG compressor; reused across frames (not thread-safe).
class JpegEncoder {
 public:
  static Result<JpegEncoder> create();
  JpegEncoder(JpegEncoder&& o) noexcept : handle_(o.handle_) { o.handle_ = nullptr; }
  JpegEncoder& operator=(JpegEncoder&& o) noexcept;
  JpegEncoder(const JpegEncoder&) = delete;
  JpegEncoder& operator=(const JpegEncoder&) = delete;
  ~JpegEncoder();

  // Encodes quality 1..100 into *out (replaced), baseline, accurate DCT.
  Status encode(const GrayView& image, int quality, std::string* out);

 private:
  explicit JpegEncoder(void* h) : handle_(h) {}
  void* handle_ = nullptr;  // tjhandle
};

// Decodes a grayscale JPEG (for tests and tools) into packed GRAY8.
Status decodeJpegGray(const std::string& jpeg, std::string* pixels, int* width, int* height);

}  // namespace paonav::tracker
