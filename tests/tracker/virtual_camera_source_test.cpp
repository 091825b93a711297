// The shipped libcamera backend in-process against libcamera's virtual camera
// (Raspberry Pi fork 0.7, built by tools/dev): buffers from the fallback
// import, frames mapped, decimated to the configured rate and equal to the
// JPEG frames played, and a restart on the same configuration.

#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "paonav/tracker/camera/libcamera_detail.h"
#include "paonav/tracker/camera/libcamera_source.h"

namespace paonav::tracker::camera {
namespace {

namespace fs = std::filesystem;

// Frames of distinct brightness ramps, written as the virtual camera's JPEGs;
// the test runs in their directory (the YAML's frames path is relative).
class VirtualCameraDir : public ::testing::Test {
 protected:
  void SetUp() override {
    char t[] = "/tmp/paonav-virtual-source-XXXXXX";
    root_ = mkdtemp(t);
    fs::create_directories(root_ / "virtual-camera-frames");
    for (int i = 0; i < 3; ++i) {
      cv::Mat img(720, 1280, CV_8UC3);
      for (int y = 0; y < img.rows; ++y)
        for (int x = 0; x < img.cols; ++x) {
          const auto v = static_cast<uint8_t>(40 + 60 * i + (x / 16 + y / 16) % 2 * 40);
          img.at<cv::Vec3b>(y, x) = cv::Vec3b(v, v, v);
        }
      cv::Mat gray;
      cv::extractChannel(img, gray, 0);
      images_.push_back(gray);
      ASSERT_TRUE(cv::imwrite((root_ / "virtual-camera-frames" / (std::to_string(i) + ".jpg")).string(), img,
                              {cv::IMWRITE_JPEG_QUALITY, 98}));
    }
    oldCwd_ = fs::current_path();
    fs::current_path(root_);
  }
  void TearDown() override {
    fs::current_path(oldCwd_);
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  // Mean absolute difference of a frame's Y plane to the closest played image.
  double closestImageError(const Frame& f) const {
    double best = 1e9;
    for (const cv::Mat& img : images_) {
      double sum = 0;
      for (int y = 0; y < f.height; y += 7)
        for (int x = 0; x < f.width; x += 5) sum += std::abs(f.data[y * f.stride + x] - img.at<uint8_t>(y, x));
      best = std::min(best, sum / ((f.height / 7 + 1) * (f.width / 5 + 1)));
    }
    return best;
  }
  fs::path root_, oldCwd_;
  std::vector<cv::Mat> images_;
};

SourceConfig config30() {
  SourceConfig c;
  c.width = 1280;
  c.height = 720;
  c.fps = 30;
  return c;
}

uint64_t counter(const FrameSource& s, const std::string& name) {
  for (const auto& [n, v] : s.counters())
    if (n == name) return v;
  ADD_FAILURE() << "no counter " << name;
  return 0;
}

TEST_F(VirtualCameraDir, virtual_camera_DeliversMappedFramesAtTheConfiguredRate) {
  auto source = createLibcameraSource("", config30());
  ASSERT_TRUE(source.ok()) << source.error().describe();
  ASSERT_TRUE((*source)->start().ok());
  const std::string d = (*source)->describe();
  EXPECT_NE(d.find("libcamera 0.7"), std::string::npos) << d;
  if (!fs::exists("/dev/dma_heap")) {
    EXPECT_NE(d.find("memfd import"), std::string::npos) << d;
  }
  std::vector<TimeNs> times;
  // Bounded by time, not by calls: the unpaced virtual camera's speed (and
  // so how many of its frames the 30 fps decimation drops) is the machine's.
  const TimeNs giveUp = MonotonicClock::instance().now() + 10 * kNsPerSec;
  while (times.size() < 12 && MonotonicClock::instance().now() < giveUp) {
    auto f = (*source)->next(500);
    ASSERT_TRUE(f.ok()) << f.error().describe();
    if (!f->has_value()) continue;
    const Frame& frame = **f;
    ASSERT_EQ(frame.width, 1280);
    ASSERT_EQ(frame.height, 720);
    ASSERT_GE(frame.stride, 1280);
    EXPECT_LT(closestImageError(frame), 3.0) << "frame " << frame.index;
    EXPECT_DOUBLE_EQ(frame.captureRow, 360.0);
    times.push_back(frame.captureTimeNs);
  }
  ASSERT_EQ(times.size(), 12u);
  // Decimated from the unpaced virtual camera to 30 fps: frame i is due i
  // periods after the first, less the quarter period of tolerance
  // (timestamps, not wall time).
  const TimeNs period = kNsPerSec / 30;
  for (size_t i = 1; i < times.size(); ++i)
    EXPECT_GE(times[i] - times[0], static_cast<TimeNs>(i) * period - period / 4) << i;
  EXPECT_EQ(counter(**source, "camera_restarts"), 0u);
  (*source)->stop();
}

TEST_F(VirtualCameraDir, virtual_camera_RestartsOnTheSameConfigurationAndKeepsStreaming) {
  auto source = createLibcameraSource("", config30());
  ASSERT_TRUE(source.ok()) << source.error().describe();
  ASSERT_TRUE((*source)->start().ok());
  auto* restartable = dynamic_cast<detail::RestartableCamera*>(source->get());
  ASSERT_NE(restartable, nullptr);
  int frames = 0;
  const TimeNs giveUp = MonotonicClock::instance().now() + 10 * kNsPerSec;
  while (frames < 6 && MonotonicClock::instance().now() < giveUp) {
    auto f = (*source)->next(500);
    ASSERT_TRUE(f.ok()) << f.error().describe();
    if (!f->has_value()) continue;
    ++frames;
    // A frame still held across the restart is requeued when released.
    if (frames == 3) {
      ASSERT_TRUE(restartable->restartCamera("test").ok());
      EXPECT_EQ(counter(**source, "camera_restarts"), 1u);
    }
  }
  EXPECT_EQ(frames, 6);
  EXPECT_EQ(counter(**source, "frames_dropped_sensor"), 0u);
  (*source)->stop();
}

}  // namespace
}  // namespace paonav::tracker::camera
