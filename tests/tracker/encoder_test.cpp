// Wire encodings: JPEG round trips through TurboJPEG with small error and
// honours the stride; raw frames are validated and packed.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "paonav/tracker/encoder.h"

namespace paonav::tracker {
namespace {

// A smooth gradient with a few hard edges (marker-like), plus padding bytes
// beyond the width filled with garbage that must never reach the output.
std::vector<uint8_t> testImage(int w, int h, int stride) {
  std::vector<uint8_t> img(static_cast<size_t>(stride) * h, 0x07);  // below every pixel value
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int v = 40 + (x * 150) / w + (y * 40) / h;
      if (x > w / 3 && x < w / 2 && y > h / 3 && y < h / 2) v = 20;
      img[static_cast<size_t>(y) * stride + x] = static_cast<uint8_t>(v);
    }
  return img;
}

double meanAbsError(const std::vector<uint8_t>& a, int stride, const std::string& packed, int w, int h) {
  double sum = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      sum += std::abs(static_cast<int>(a[static_cast<size_t>(y) * stride + x]) -
                      static_cast<int>(static_cast<uint8_t>(packed[static_cast<size_t>(y) * w + x])));
  return sum / (static_cast<double>(w) * h);
}

class JpegRoundTripTest : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(JpegRoundTripTest, DecodesToTheSameImageWithinASmallMeanError) {
  const auto [quality, padding] = GetParam();
  const int w = 320, h = 240, stride = w + padding;
  const auto img = testImage(w, h, stride);
  auto enc = JpegEncoder::create();
  ASSERT_TRUE(enc.ok());
  std::string jpeg;
  ASSERT_TRUE(enc->encode({img.data(), w, h, stride}, quality, &jpeg).ok());
  ASSERT_GT(jpeg.size(), 2u);
  EXPECT_EQ(static_cast<uint8_t>(jpeg[0]), 0xFF);  // SOI marker
  EXPECT_EQ(static_cast<uint8_t>(jpeg[1]), 0xD8);
  std::string pixels;
  int dw = 0, dh = 0;
  ASSERT_TRUE(decodeJpegGray(jpeg, &pixels, &dw, &dh).ok());
  EXPECT_EQ(dw, w);
  EXPECT_EQ(dh, h);
  const double mae = meanAbsError(img, stride, pixels, w, h);
  EXPECT_LT(mae, quality >= 90 ? 0.8 : 2.0) << "quality " << quality;
}

INSTANTIATE_TEST_SUITE_P(QualitiesAndStrides, JpegRoundTripTest,
                         ::testing::Combine(::testing::Values(kDefaultJpegQuality, 90, 100),
                                            ::testing::Values(0, 13, 64)));

TEST(JpegEncoderTest, HigherQualityGivesLargerFiles) {
  const auto img = testImage(320, 240, 320);
  auto enc = JpegEncoder::create();
  std::string lo, hi;
  ASSERT_TRUE(enc->encode({img.data(), 320, 240, 320}, 30, &lo).ok());
  ASSERT_TRUE(enc->encode({img.data(), 320, 240, 320}, 95, &hi).ok());
  EXPECT_LT(lo.size(), hi.size());
}

TEST(JpegEncoderTest, RejectsBadQualityAndBadImages) {
  const auto img = testImage(64, 48, 64);
  auto enc = JpegEncoder::create();
  std::string out;
  EXPECT_EQ(enc->encode({img.data(), 64, 48, 64}, 0, &out).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(enc->encode({img.data(), 64, 48, 64}, 101, &out).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(enc->encode({img.data(), 64, 48, 32}, 80, &out).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(enc->encode({nullptr, 64, 48, 64}, 80, &out).error().code, ErrorCode::kInvalidArgument);
}

TEST(JpegDecodeTest, RejectsDataThatIsNotJpeg) {
  std::string pixels;
  int w = 0, h = 0;
  EXPECT_FALSE(decodeJpegGray("definitely not a jpeg", &pixels, &w, &h).ok());
}

TEST(RawEncodingTest, PacksRowsAndDropsStridePadding) {
  const int w = 50, h = 7, stride = 64;
  const auto img = testImage(w, h, stride);
  std::string out;
  ASSERT_TRUE(encodeRaw({img.data(), w, h, stride}, &out).ok());
  ASSERT_EQ(out.size(), static_cast<size_t>(w * h));
  EXPECT_EQ(meanAbsError(img, stride, out, w, h), 0.0);
  EXPECT_EQ(out.find(static_cast<char>(0x07)), std::string::npos);
}

TEST(RawEncodingTest, ValidatesSizeAndStride) {
  std::vector<uint8_t> buf(100 * 100);
  std::string out;
  EXPECT_EQ(encodeRaw({buf.data(), 0, 10, 10}, &out).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(encodeRaw({buf.data(), 10, -1, 10}, &out).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(encodeRaw({buf.data(), 20000, 1, 20000}, &out).error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(encodeRaw({buf.data(), 10, 10, 9}, &out).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(encodeRaw({nullptr, 10, 10, 10}, &out).error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(encodeRaw({buf.data(), 10, 10, 10}, &out).ok());
}

TEST(EncodingNameTest, ParsesBothNamesAndRejectsOthers) {
  EXPECT_EQ(*parseEncoding("jpeg"), Encoding::kJpeg);
  EXPECT_EQ(*parseEncoding("raw"), Encoding::kRaw);
  EXPECT_FALSE(parseEncoding("png").ok());
}

}  // namespace
}  // namespace paonav::tracker
