// The content checks paonavd applies to a CameraFrame before and after its
// admission (frame_content.h): what is refused, with which reason, and the
// view the pipeline gets of what is accepted.
#include <gtest/gtest.h>
#include <turbojpeg.h>

#include <string>
#include <vector>

#include "paonav/daemon/frame_content.h"

namespace paonav::daemon {
namespace {

v1::CameraFrame gray(uint32_t w, uint32_t h, uint32_t stride, size_t bytes) {
  v1::CameraFrame f;
  f.set_encoding(v1::PIXEL_ENCODING_GRAY8);
  f.set_width(w);
  f.set_height(h);
  f.set_stride(stride);
  f.set_data(std::string(bytes, '\x40'));
  return f;
}

std::string jpegOf(int w, int h) {
  std::vector<uint8_t> img(static_cast<size_t>(w * h), 128);
  tjhandle enc = tjInitCompress();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  EXPECT_EQ(tjCompress2(enc, img.data(), w, w, h, TJPF_GRAY, &out, &size, TJSAMP_GRAY, 90, 0), 0);
  std::string s(reinterpret_cast<char*>(out), size);
  tjFree(out);
  tjDestroy(enc);
  return s;
}

v1::CameraFrame jpeg(uint32_t w, uint32_t h, std::string data) {
  v1::CameraFrame f;
  f.set_encoding(v1::PIXEL_ENCODING_JPEG);
  f.set_width(w);
  f.set_height(h);
  f.set_data(std::move(data));
  return f;
}

TEST(FrameContent, AGray8FrameWhoseDataMatchesItsHeaderIsViewedInPlace) {
  const auto f = gray(64, 48, 80, 80 * 48);
  ASSERT_TRUE(checkFrameHeader(f, JpegDecoder{}).ok());
  JpegDecoder d;
  GrayImage buffer;
  auto v = frameImage(f, &d, &buffer);
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(v->data, reinterpret_cast<const uint8_t*>(f.data().data()));
  EXPECT_EQ(v->width, 64);
  EXPECT_EQ(v->height, 48);
  EXPECT_EQ(v->stride, 80);
}

TEST(FrameContent, AGray8FrameThatLiesAboutItsSizeIsRefusedBeforeAdmission) {
  for (const auto& f : {gray(64, 48, 64, 64 * 48 - 1), gray(64, 48, 64, 64 * 48 + 1),
                        gray(64, 48, 63, 63 * 48), gray(0, 48, 0, 0), gray(64, 0, 64, 0)}) {
    auto st = checkFrameHeader(f, JpegDecoder{});
    ASSERT_FALSE(st.ok());
    EXPECT_EQ(st.error().message, "frame content disagrees with its header");
  }
  auto other = gray(64, 48, 64, 64 * 48);
  other.set_encoding(v1::PIXEL_ENCODING_UNSPECIFIED);
  EXPECT_FALSE(checkFrameHeader(other, JpegDecoder{}).ok());
}

TEST(FrameContent, AJpegFrameDecodesToTheSizeItsHeaderSays) {
  const auto f = jpeg(40, 24, jpegOf(40, 24));
  ASSERT_TRUE(checkFrameHeader(f, JpegDecoder{}).ok());
  JpegDecoder d;
  GrayImage buffer;
  auto v = frameImage(f, &d, &buffer);
  ASSERT_TRUE(v.ok()) << v.error().describe();
  EXPECT_EQ(v->data, buffer.pixels.data());
  EXPECT_EQ(v->width, 40);
  EXPECT_EQ(v->height, 24);
  EXPECT_NEAR(v->data[5 * 40 + 7], 128, 2);
}

TEST(FrameContent, AJpegOfAnotherSizeThanItsHeaderIsRefused) {
  JpegDecoder d;
  GrayImage buffer;
  auto v = frameImage(jpeg(40, 25, jpegOf(40, 24)), &d, &buffer);
  ASSERT_FALSE(v.ok());
  EXPECT_EQ(v.error().message, "JPEG size disagrees with the frame header");
}

TEST(FrameContent, AnUndecodableJpegIsRefusedAndSaysWhy) {
  JpegDecoder d;
  GrayImage buffer;
  const std::string whole = jpegOf(40, 24);
  for (const std::string& bad : {std::string("not a jpeg"), whole.substr(0, 12)}) {
    auto v = frameImage(jpeg(40, 24, bad), &d, &buffer);
    ASSERT_FALSE(v.ok());
    EXPECT_EQ(v.error().message.rfind("undecodable JPEG: ", 0), 0u) << v.error().message;
  }
}

}  // namespace
}  // namespace paonav::daemon
