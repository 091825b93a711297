#pragma once
// JPEG encoding split over threads: the frame is cut into horizontal strips,
// each strip is encoded by its own TurboJPEG compressor on its own thread at
// the same time, and the strips are joined into ONE baseline JPEG that any
// decoder reads. The join is exact, not an approximation: a grayscale JPEG
// codes each 8x8 block on its own, and a restart marker at each strip
// boundary resets the only state that crosses blocks (the DC prediction and
// the bit buffer), which is the state a fresh encoder starts a strip with.
// So the pixels decoded from the joined JPEG are those of one encode with a
// restart interval of one strip; the stream is ~2 bytes per strip larger.
//
// Why: at 60 fps 720p, JPEG encoding is most of the tracking unit's per-frame
// work and sits on the latency path (capture -> nav publish); the boards have
// four cores (README, Benchmarks).

#include <memory>
#include <string>
#include <vector>

#include "paonav/tracker/encoder.h"

namespace paonav::tracker {

// Joins the JPEGs of consecutive horizontal strips of one image, all encoded
// by TurboJPEG as grayscale at the same quality with the same width: every
// strip but the last `stripRows` rows high (a multiple of 8), the last the
// rest of `height`. Fails, naming what is wrong, on a strip that is not a
// sequential one-component JPEG of that geometry, or when one strip holds
// more than 65535 blocks (the largest restart interval).
Status joinJpegStrips(const std::vector<std::string>& strips, int width, int height, int stripRows,
                      std::string* out);

// The strips' rows for an image `height` rows high split `strips` ways: a
// multiple of 8 (one block row), the last strip taking the rest.
int jpegStripRows(int height, int strips);

class StripJpegEncoder {
 public:
  static constexpr int kMaxStrips = 8;
  // strips: 1 (one compressor, on the calling thread) .. kMaxStrips.
  static Result<StripJpegEncoder> create(int strips);
  StripJpegEncoder(StripJpegEncoder&&) noexcept;
  StripJpegEncoder& operator=(StripJpegEncoder&&) noexcept;
  ~StripJpegEncoder();  // stops and joins the threads

  // Encodes quality 1..100 into *out (replaced): baseline, grayscale. The
  // calling thread encodes the first strip and waits for the others.
  Status encode(const GrayView& image, int quality, std::string* out);
  int strips() const;

 private:
  struct Pool;
  explicit StripJpegEncoder(std::unique_ptr<Pool> pool);
  std::unique_ptr<Pool> pool_;
};

}  // namespace paonav::tracker
