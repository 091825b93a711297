// JPEG encoded in strips on several threads: the joined stream is one
// baseline JPEG whose pixels are exactly those of a single encode, for any
// size and strip count, frame after frame; a join of mismatched strips fails
// with a message naming the strip.

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "paonav/tracker/strip_encoder.h"

namespace paonav::tracker {
namespace {

// Sensor-like content: a gradient, a dark square and hashed noise (noise is
// what makes camera JPEGs large), with garbage beyond the width.
std::vector<uint8_t> noisyImage(int w, int h, int stride, uint32_t seed) {
  std::vector<uint8_t> img(static_cast<size_t>(stride) * h, 0xEE);
  uint32_t s = seed * 2654435761u + 1;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      s = s * 1664525u + 1013904223u;
      int v = 40 + (x * 150) / w + (y * 40) / h + static_cast<int>((s >> 24) % 9) - 4;
      if (x > w / 3 && x < w / 2 && y > h / 3 && y < h / 2) v = 20;
      img[static_cast<size_t>(y) * stride + x] = static_cast<uint8_t>(v);
    }
  return img;
}

std::string decoded(const std::string& jpeg, int w, int h) {
  std::string pixels;
  int dw = 0, dh = 0;
  EXPECT_TRUE(decodeJpegGray(jpeg, &pixels, &dw, &dh).ok());
  EXPECT_EQ(dw, w);
  EXPECT_EQ(dh, h);
  return pixels;
}

int countRestartMarkers(const std::string& jpeg) {
  int n = 0;
  for (size_t i = 0; i + 1 < jpeg.size(); ++i)
    if (static_cast<uint8_t>(jpeg[i]) == 0xFF && (static_cast<uint8_t>(jpeg[i + 1]) & 0xF8) == 0xD0) ++n;
  return n;
}

class StripJpegTest : public ::testing::TestWithParam<std::tuple<int, int, int>> {};

TEST_P(StripJpegTest, DecodesToExactlyThePixelsOfOneEncode) {
  const auto [w, h, strips] = GetParam();
  const int stride = w + 5;
  auto plain = JpegEncoder::create();
  auto striped = StripJpegEncoder::create(strips);
  ASSERT_TRUE(plain.ok() && striped.ok());
  EXPECT_EQ(striped->strips(), strips);
  std::string one, joined;
  // Several frames through the same threads: each one is its own.
  for (uint32_t frame = 0; frame < 3; ++frame) {
    const auto img = noisyImage(w, h, stride, frame);
    const GrayView view{img.data(), w, h, stride};
    ASSERT_TRUE(plain->encode(view, 65, &one).ok());
    ASSERT_TRUE(striped->encode(view, 65, &joined).ok());
    ASSERT_EQ(decoded(joined, w, h), decoded(one, w, h)) << "frame " << frame;
    const int blockRows = (h + 7) / 8;
    const int used = (blockRows + jpegStripRows(h, strips) / 8 - 1) / (jpegStripRows(h, strips) / 8);
    EXPECT_EQ(countRestartMarkers(joined), used - 1);
    // Per strip a restart marker (2 bytes), its padding (< 1) and a first DC
    // coded from 0 instead of its neighbour (< 3); and the DRI segment (6).
    EXPECT_LE(joined.size(), one.size() + 6 + 6 * static_cast<size_t>(used));
  }
}

INSTANTIATE_TEST_SUITE_P(SizesAndStrips, StripJpegTest,
                         ::testing::Combine(::testing::Values(1280, 333, 16), ::testing::Values(720, 250, 8),
                                            ::testing::Values(1, 2, 3, 4, 8)));

TEST(StripJpegTest, StripRowsAreWholeBlockRowsAndCoverTheImage) {
  EXPECT_EQ(jpegStripRows(720, 1), 720);
  EXPECT_EQ(jpegStripRows(720, 2), 360);
  EXPECT_EQ(jpegStripRows(720, 4), 184);  // 90 block rows: 23 + 23 + 23 + 21
  EXPECT_EQ(jpegStripRows(250, 3), 88);
  EXPECT_EQ(jpegStripRows(8, 4), 8);  // fewer block rows than strips: one row each
}

TEST(StripJpegTest, RefusesAStripCountOutsideItsRange) {
  EXPECT_FALSE(StripJpegEncoder::create(0).ok());
  EXPECT_FALSE(StripJpegEncoder::create(StripJpegEncoder::kMaxStrips + 1).ok());
}

TEST(StripJpegTest, AJoinOfMismatchedStripsNamesTheStrip) {
  auto enc = JpegEncoder::create();
  ASSERT_TRUE(enc.ok());
  const auto a = noisyImage(64, 32, 64, 1), b = noisyImage(48, 32, 48, 2);
  std::string top, bottom, out;
  ASSERT_TRUE(enc->encode({a.data(), 64, 32, 64}, 65, &top).ok());
  ASSERT_TRUE(enc->encode({b.data(), 48, 32, 48}, 65, &bottom).ok());
  auto st = joinJpegStrips({top, bottom}, 64, 64, 32, &out);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("strip 1"), std::string::npos) << st.error().message;
  // Rows that do not add up to the image.
  EXPECT_FALSE(joinJpegStrips({top, top}, 64, 72, 32, &out).ok());
  // A strip height that is not whole block rows.
  EXPECT_FALSE(joinJpegStrips({top}, 64, 32, 30, &out).ok());
  // Not a JPEG.
  st = joinJpegStrips({top, "not a jpeg"}, 64, 64, 32, &out);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().message.find("strip 1"), std::string::npos) << st.error().message;
  EXPECT_TRUE(joinJpegStrips({top, top}, 64, 64, 32, &out).ok());
}

TEST(StripJpegTest, ReportsABadQualityFromAnyStrip) {
  auto striped = StripJpegEncoder::create(3);
  ASSERT_TRUE(striped.ok());
  const auto img = noisyImage(64, 64, 64, 3);
  std::string out;
  EXPECT_FALSE(striped->encode({img.data(), 64, 64, 64}, 0, &out).ok());
  EXPECT_TRUE(striped->encode({img.data(), 64, 64, 64}, 65, &out).ok());  // the threads carry on
}

}  // namespace
}  // namespace paonav::tracker
