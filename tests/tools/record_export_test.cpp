// paonav-recording export: what a recording holds comes out as the CSV and
// JSON tables and the frame directory it promises, and that directory plays
// again through the tracker's own image source (paonav-tracker --camera
// images:DIR), pixel for pixel for GRAY8 frames.
#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "export.h"
#include "paonav/common/clock.h"
#include "paonav/common/recording_writer.h"
#include "paonav/tracker/images/image_source.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/imu.pb.h"
#include "paonav/v1/nav.pb.h"
#include "recording_set.h"

namespace paonav::record {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 64, kH = 48, kStride = 80;  // a padded GRAY8 row: the export drops the padding

std::string pixels(int seed) {
  std::string px(static_cast<size_t>(kStride) * kH, '\xee');  // padding bytes stay 0xee
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) px[static_cast<size_t>(y) * kStride + x] = static_cast<char>((x * 3 + y * 5 + seed) & 0xff);
  return px;
}

v1::RecordEnvelope envelope(v1::RecordKind kind, const std::string& source, const std::string& topic,
                            const std::string& payload, TimeNs t) {
  v1::RecordEnvelope e;
  e.set_kind(kind);
  e.set_source(source);
  e.set_topic(topic);
  e.set_payload(payload);
  e.set_receive_time_ns(t);
  return e;
}

std::string grayFrame(int seed, uint64_t sequence) {
  v1::CameraFrame f;
  f.mutable_header()->set_sequence(sequence);
  f.mutable_header()->set_capture_time_ns(5000 + static_cast<int64_t>(sequence));
  f.set_width(kW);
  f.set_height(kH);
  f.set_stride(kStride);
  f.set_encoding(v1::PIXEL_ENCODING_GRAY8);
  f.set_data(pixels(seed));
  return f.SerializeAsString();
}

std::string jpegFrame(uint64_t sequence) {
  cv::Mat img(kH, kW, CV_8UC1, cv::Scalar(90));
  std::vector<uchar> jpeg;
  EXPECT_TRUE(cv::imencode(".jpg", img, jpeg));
  v1::CameraFrame f;
  f.mutable_header()->set_sequence(sequence);
  f.set_width(kW);
  f.set_height(kH);
  f.set_stride(kW);
  f.set_encoding(v1::PIXEL_ENCODING_JPEG);
  f.set_data(std::string(jpeg.begin(), jpeg.end()));
  return f.SerializeAsString();
}

std::string imuSample(uint64_t sequence, double qw, double qz) {
  v1::ImuSample s;
  s.mutable_header()->set_sequence(sequence);
  s.mutable_header()->set_capture_time_ns(7000 + static_cast<int64_t>(sequence));
  s.mutable_q_r_i()->set_w(qw);
  s.mutable_q_r_i()->set_z(qz);
  s.mutable_angular_rate_i()->set_x(0.25);
  s.mutable_calibration()->set_system(3);
  return s.SerializeAsString();
}

std::string navState(uint64_t sequence, v1::NavMode mode, double inclination) {
  v1::NavState n;
  n.mutable_header()->set_sequence(sequence);
  n.set_mode(mode);
  n.set_live(mode == v1::NAV_MODE_TRACKING_OPTICAL);
  n.mutable_current()->mutable_radiographic()->set_inclination_deg(inclination);
  n.mutable_current()->mutable_radiographic()->set_anteversion_deg(15.5);
  n.set_reason(mode == v1::NAV_MODE_TRACKING_OPTICAL ? "" : "not \"registered\" yet");
  return n.SerializeAsString();
}

std::vector<std::string> lines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<std::string> fields(const std::string& csvLine) {
  std::vector<std::string> out;
  std::stringstream s(csvLine);
  for (std::string f; std::getline(s, f, ',');) out.push_back(f);
  return out;
}

class RecordingExport : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("paonav-export-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    RecordingOptions o;
    o.directory = dir_ / "rec";
    v1::RecordingHeader h;
    h.set_config_toml("[fusion]\nfilter = \"mekf\"\n");
    RecordingWriter w(o, h);
    auto add = [&](v1::RecordEnvelope e) { w.append(e); };
    add(envelope(v1::RECORD_KIND_INPUT, "marker", "imu", imuSample(1, 1.0, 0.0), 1'000));
    add(envelope(v1::RECORD_KIND_INPUT, "tracker", "frame", grayFrame(1, 10), 2'000));
    add(envelope(v1::RECORD_KIND_NAV, "host", "nav", navState(1, v1::NAV_MODE_NOT_CALIBRATED, 0.0), 2'100));
    add(envelope(v1::RECORD_KIND_INPUT, "marker", "imu", imuSample(2, 0.6, 0.8), 3'000));
    // A frame a newer one replaced before processing: the camera saw it, so it is exported.
    add(envelope(v1::RECORD_KIND_FRAME_SUPERSEDED, "tracker", "frame", grayFrame(2, 11), 4'000));
    add(envelope(v1::RECORD_KIND_INPUT, "tracker", "frame", jpegFrame(12), 5'000));
    add(envelope(v1::RECORD_KIND_INPUT, "tracker", "frame", "not a CameraFrame \xff\xff", 5'500));
    add(envelope(v1::RECORD_KIND_INPUT, "tracker", "health", "health is not exported", 5'600));
    add(envelope(v1::RECORD_KIND_NAV, "host", "nav", navState(2, v1::NAV_MODE_TRACKING_OPTICAL, 41.25), 6'000));
    w.flush();
  }
  void TearDown() override { fs::remove_all(dir_); }

  Result<ExportCounts> exportTo(const ExportOptions& o) {
    PAONAV_ASSIGN_OR_RETURN(RecordingSet set, RecordingSet::open(dir_ / "rec"));
    return exportRecording(set, o);
  }

  fs::path dir_;
};

TEST_F(RecordingExport, WritesNavAndImuAsCsvWithOneRowPerRecord) {
  ExportOptions o;
  o.navFile = (dir_ / "out" / "nav.csv").string();
  o.imuFile = (dir_ / "out" / "imu.csv").string();
  auto n = exportTo(o);
  ASSERT_TRUE(n.ok()) << n.error().describe();
  EXPECT_EQ(n->nav, 2u);
  EXPECT_EQ(n->imu, 2u);
  EXPECT_EQ(n->frames, 0u) << "no --frames: no frame is written";

  const auto nav = lines(o.navFile);
  ASSERT_EQ(nav.size(), 3u);
  EXPECT_EQ(fields(nav[0])[0], "receive_time_ns");
  const auto first = fields(nav[1]);
  EXPECT_EQ(first[0], "2100");
  EXPECT_EQ(first[3], "NAV_MODE_NOT_CALIBRATED");
  EXPECT_EQ(first.back(), "\"not \"\"registered\"\" yet\"") << "the reason is one quoted CSV field";
  const auto second = fields(nav[2]);
  EXPECT_EQ(second[0], "6000");
  EXPECT_EQ(second[2], "2");
  EXPECT_EQ(second[3], "NAV_MODE_TRACKING_OPTICAL");
  EXPECT_EQ(second[4], "1");
  EXPECT_EQ(std::stod(second[5]), 41.25);
  EXPECT_EQ(std::stod(second[6]), 15.5);

  const auto imu = lines(o.imuFile);
  ASSERT_EQ(imu.size(), 3u);
  const auto q = fields(imu[2]);
  EXPECT_EQ(q[0], "3000");
  EXPECT_EQ(q[1], "7002");
  EXPECT_EQ(std::stod(q[3]), 0.6);
  EXPECT_EQ(std::stod(q[6]), 0.8);
  EXPECT_EQ(std::stod(q[7]), 0.25);
}

TEST_F(RecordingExport, WritesJsonArraysOfTheWholeMessages) {
  ExportOptions o;
  o.navFile = (dir_ / "nav.json").string();
  o.imuFile = (dir_ / "imu.json").string();
  ASSERT_TRUE(exportTo(o).ok());
  std::ifstream navIn(o.navFile), imuIn(o.imuFile);
  const auto nav = nlohmann::json::parse(navIn);
  const auto imu = nlohmann::json::parse(imuIn);
  ASSERT_EQ(nav.size(), 2u);
  EXPECT_EQ(nav[1]["receive_time_ns"], 6000);
  EXPECT_EQ(nav[1]["message"]["mode"], "NAV_MODE_TRACKING_OPTICAL");
  EXPECT_EQ(nav[1]["message"]["current"]["radiographic"]["inclination_deg"], 41.25);
  ASSERT_EQ(imu.size(), 2u);
  EXPECT_EQ(imu[0]["message"]["header"]["sequence"], "1");
  EXPECT_EQ(imu[1]["message"]["q_r_i"]["z"], 0.8);
}

TEST_F(RecordingExport, FramesPlayAgainThroughTheTrackersImageSource) {
  if (!tracker::images::imagesSupported()) GTEST_SKIP() << "this tracker build has no image replay";
  ExportOptions o;
  o.framesDir = (dir_ / "frames").string();
  auto n = exportTo(o);
  ASSERT_TRUE(n.ok()) << n.error().describe();
  EXPECT_EQ(n->frames, 3u);
  EXPECT_EQ(n->unparsable, 1u) << "the frame record that is not a CameraFrame is counted, not written";
  const auto index = lines(dir_ / "frames" / "index.csv");
  ASSERT_EQ(index.size(), 4u);
  EXPECT_EQ(index[1], "frame-000001.pgm,2000,5010,10");
  EXPECT_EQ(fields(index[3])[0], "frame-000003.jpg");

  ManualClock clock(1'000'000'000);
  tracker::SourceConfig c;
  c.fps = 30;
  auto src = tracker::images::createImageSource(o.framesDir, c, {}, clock);
  ASSERT_TRUE(src.ok()) << src.error().describe();
  ASSERT_TRUE((*src)->start().ok());
  for (int i = 0; i < 3; ++i) {
    auto f = (*src)->next(1000);
    ASSERT_TRUE(f.ok()) << "frame " << i << ": " << f.error().describe();
    ASSERT_TRUE(f->has_value());
    const tracker::Frame& frame = **f;
    ASSERT_EQ(frame.width, kW);
    ASSERT_EQ(frame.height, kH);
    if (i < 2) {
      // GRAY8 frames come back exactly, without the row padding.
      const std::string want = pixels(i + 1);
      int wrong = 0;
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x)
          wrong += frame.data[static_cast<size_t>(y) * frame.stride + x] !=
                   static_cast<uint8_t>(want[static_cast<size_t>(y) * kStride + x]);
      EXPECT_EQ(wrong, 0) << "frame " << i;
    } else {
      EXPECT_NEAR(frame.data[0], 90, 2) << "the JPEG frame decodes to its grey";
    }
  }
  EXPECT_FALSE((*src)->next(1000).ok()) << "index.csv is not played as a frame";
  EXPECT_TRUE((*src)->finished());
}

}  // namespace
}  // namespace paonav::record
