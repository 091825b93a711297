// Image replay: a directory of files in name order at the requested rate,
// as GRAY8, then a clean end (or a loop).

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/tracker/images/image_source.h"

namespace paonav::tracker::images {
namespace {

namespace fs = std::filesystem;

class ImageSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("paonav-images-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // Written out of order: replay must sort by name. Colour on purpose.
    for (int i : {2, 0, 1}) {
      cv::Mat img(48, 64, CV_8UC3, cv::Scalar(10 * i, 10 * i, 10 * i));
      cv::imwrite((dir_ / ("frame_" + std::to_string(i) + ".png")).string(), img);
    }
    fs::path junk = dir_ / "notes.txt";
    FILE* f = std::fopen(junk.c_str(), "w");
    std::fputs("not an image", f);
    std::fclose(f);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(ImageSourceTest, ReplaysFilesInNameOrderAtTheRateThenFinishes) {
  ManualClock clock(1'000'000'000);
  SourceConfig c;
  c.fps = 10;
  auto src = createImageSource(dir_.string(), c, {}, clock);
  ASSERT_TRUE(src.ok()) << src.error().describe();
  ASSERT_TRUE((*src)->start().ok());
  for (int i = 0; i < 3; ++i) {
    auto f = (*src)->next(1000);
    ASSERT_TRUE(f.ok()) << f.error().describe();
    ASSERT_TRUE(f->has_value());
    const Frame& frame = **f;
    EXPECT_EQ(frame.index, static_cast<uint64_t>(i));
    EXPECT_EQ(frame.width, 64);
    EXPECT_EQ(frame.height, 48);
    EXPECT_EQ(frame.data[0], 10 * i);  // GRAY8 of the i-th file
    EXPECT_EQ(frame.captureTimeNs, 1'000'000'000 + i * 100'000'000);
  }
  auto end = (*src)->next(1000);
  EXPECT_FALSE(end.ok());
  EXPECT_TRUE((*src)->finished());
}

TEST_F(ImageSourceTest, LoopsWhenAsked) {
  ManualClock clock;
  SourceConfig c;
  c.fps = 100;
  auto src = createImageSource(dir_.string(), c, {.loop = true, .resize = false}, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  for (int i = 0; i < 7; ++i) {
    auto f = (*src)->next(1000);
    ASSERT_TRUE(f.ok() && f->has_value());
    EXPECT_EQ((**f).data[0], 10 * (i % 3));
  }
  EXPECT_FALSE((*src)->finished());
}

TEST_F(ImageSourceTest, ResizesToTheConfiguredSizeWhenAsked) {
  ManualClock clock;
  SourceConfig c;
  c.width = 32;
  c.height = 24;
  auto src = createImageSource(dir_.string(), c, {.loop = false, .resize = true}, clock);
  ASSERT_TRUE(src.ok());
  ASSERT_TRUE((*src)->start().ok());
  auto f = (*src)->next(1000);
  ASSERT_TRUE(f.ok() && f->has_value());
  EXPECT_EQ((**f).width, 32);
  EXPECT_EQ((**f).height, 24);
}

TEST(ImageSourceVideoTest, ReplaysAVideoFileAsGray8) {
  // OpenCV's built-in MJPEG writer/reader: no codec packages needed.
  const fs::path file = fs::temp_directory_path() / ("paonav-video-" + std::to_string(::getpid()) + ".avi");
  {
    cv::VideoWriter w(file.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30,
                      cv::Size(64, 48), true);
    ASSERT_TRUE(w.isOpened());
    for (int i = 0; i < 4; ++i) w.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i, 40 * i, 40 * i)));
  }
  ManualClock clock;
  SourceConfig c;
  c.fps = 30;
  auto src = createImageSource(file.string(), c, {}, clock);
  ASSERT_TRUE(src.ok()) << src.error().describe();
  ASSERT_TRUE((*src)->start().ok());
  int frames = 0;
  for (;;) {
    auto f = (*src)->next(1000);
    if (!f.ok()) break;
    ASSERT_TRUE(f->has_value());
    EXPECT_EQ((**f).width, 64);
    EXPECT_NEAR((**f).data[64 * 24 + 32], 40 * frames, 4);  // JPEG-coded gray
    ++frames;
  }
  EXPECT_EQ(frames, 4);
  EXPECT_TRUE((*src)->finished());
  fs::remove(file);
}

TEST(ImageSourceErrorsTest, MissingPathsAndEmptyDirectoriesAreNotFound) {
  ManualClock clock;
  EXPECT_EQ(createImageSource("/nonexistent/paonav", {}, {}, clock).error().code, ErrorCode::kNotFound);
  const fs::path empty = fs::temp_directory_path() / ("paonav-empty-" + std::to_string(::getpid()));
  fs::create_directories(empty);
  EXPECT_EQ(createImageSource(empty.string(), {}, {}, clock).error().code, ErrorCode::kNotFound);
  fs::remove_all(empty);
  EXPECT_TRUE(imagesSupported());
}

}  // namespace
}  // namespace paonav::tracker::images
