#pragma once
// Helpers for the daemon's process-level tests: temp dirs, an intrinsics
// file, fake device publishers on ephemeral ports (child processes and free
// ports come from tests/support).

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <opencv2/aruco.hpp>
#include <optional>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "paonav/common/atomic_file.h"
#include "paonav/common/clock.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/transport.h"
#include "paonav/daemon/config.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/imu.pb.h"
#include "paonav/testing/ports.h"

namespace paonav::daemon::test {

inline std::filesystem::path freshDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("paonav-it-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::filesystem::path writeIntrinsics(const std::filesystem::path& dir, int w, int h) {
  const auto p = dir / "camera.yaml";
  cv::FileStorage fs(p.string(), cv::FileStorage::WRITE);
  fs << "image_width" << w << "image_height" << h;
  fs << "camera_matrix" << (cv::Mat_<double>(3, 3) << w * 0.8, 0, w / 2.0, 0, w * 0.8, h / 2.0, 0, 0, 1);
  fs << "distortion_coefficients" << (cv::Mat_<double>(1, 5) << 0, 0, 0, 0, 0);
  return p;
}

// The audit log's entries, one JSON object per line (a line that does not parse is a discarded value).
inline std::vector<nlohmann::json> auditEntries(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  std::istringstream in(readFile(file).valueOr(""));
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line, nullptr, false));
  return out;
}

inline int portOf(const std::string& endpoint) { return std::stoi(endpoint.substr(endpoint.rfind(':') + 1)); }

// A port nobody listens on (bound once, then released).
inline int unusedPort() { return paonav::testing::freeTcpPort(); }

// A still gyro's reading: a real one is never exactly zero (the BNO055's
// noise is ~0.1 deg/s), and paonavd takes a sample repeated bit for bit,
// rate included, for a hung chip. Deterministic in t: +-0.1 deg/s per axis.
inline Vec3 gyroNoise(TimeNs t) {
  uint64_t x = static_cast<uint64_t>(t) + 0x9e3779b97f4a7c15ull;  // splitmix64
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    x += 0x9e3779b97f4a7c15ull;
    uint64_t z = x;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    v[i] = (static_cast<double>(z >> 11) / 9007199254740992.0 * 2.0 - 1.0) * 0.1 * kPi / 180.0;
  }
  return v;
}

// Stand-ins for the tracker and the marker: real sockets, valid messages.
class FakeDevices {
 public:
  FakeDevices(int width, int height) : width_(width), height_(height) {
    marker_.emplace(Publisher::bind("tcp://127.0.0.1:*").value());
    tracker_.emplace(Publisher::bind("tcp://127.0.0.1:*", videoSocketOptions()).value());
    image_.assign(static_cast<size_t>(width * height), 128);
  }
  std::string markerEndpoint() const { return marker_->endpoint(); }
  std::string trackerEndpoint() const { return tracker_->endpoint(); }
  Publisher& marker() { return *marker_; }
  Publisher& tracker() { return *tracker_; }

  bool imuOn = true, framesOn = true;
  TimeNs lastImuSent = -1;
  uint64_t session = 42;
  std::string markerDeviceId = "marker-07";
  uint32_t fusionEpoch = 0;               // ImuSample.fusion_epoch (0: not reported)
  TimeNs imuCaptureOffset = 0;            // added to the IMU capture time (a clock that jumped)
  TimeNs imuClockOffset = 0;              // added to the IMU capture and publish times (the device clock)
  // Called after each regular IMU sample (to interleave crafted ones).
  std::function<void(FakeDevices&, TimeNs)> afterImu;
  // R_R_I and the gyro rate as functions of the capture time (default: still).
  std::function<Quat(TimeNs)> imuOrientation = [](TimeNs) { return Quat::Identity(); };
  std::function<Vec3(TimeNs)> imuRate = gyroNoise;
  // One crafted IMU sample, in sequence, stamped at captureTime (and
  // published at publishTime, when given).
  void publishImuAt(TimeNs captureTime, const Quat& q, std::optional<TimeNs> publishTime = {}) {
    v1::ImuSample s;
    stamp(s.mutable_header(), imuSeq_++, captureTime);
    s.mutable_header()->set_publish_time_ns(publishTime.value_or(captureTime));
    toProto(q, s.mutable_q_r_i());
    toProto(Vec3::Zero(), s.mutable_angular_rate_i());
    s.set_fusion_epoch(fusionEpoch);
    (void)marker_->publish("imu", s);
  }
  // One crafted frame, in sequence, stamped at captureTime.
  void publishFrameAt(TimeNs captureTime) { publishFrame(captureTime, captureTime); }
  // The device program restarts: a new session, sequences from 1 again.
  void restart() {
    ++session;
    imuSeq_ = frameSeq_ = 1;
  }
  // Frames that show ArUco marker `id` (DICT_4X4_50), `side` px, frontal in
  // the middle of a light image, from now on.
  void showMarker(int id, int side) {
    cv::Mat img(height_, width_, CV_8UC1, cv::Scalar(230));
    cv::Mat marker;
    cv::aruco::drawMarker(cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50), id, side, marker);
    marker.copyTo(img(cv::Rect((width_ - side) / 2, (height_ - side) / 2, side, side)));
    image_.assign(img.datastart, img.dataend);
  }
  // Frames of another size from now on.
  void setFrameSize(int width, int height) {
    width_ = width;
    height_ = height;
    image_.assign(static_cast<size_t>(width * height), 128);
  }

  // Publishes what is due now (IMU 100 Hz, frames 30 Hz).
  void step() {
    const TimeNs now = MonotonicClock::instance().now();
    if (imuOn && now >= nextImu_) {
      v1::ImuSample s;
      stamp(s.mutable_header(), imuSeq_++, now + imuClockOffset);
      s.mutable_header()->set_capture_time_ns(now + imuClockOffset + imuCaptureOffset);
      toProto(imuOrientation(now), s.mutable_q_r_i());
      toProto(imuRate(now), s.mutable_angular_rate_i());
      s.set_fusion_epoch(fusionEpoch);
      s.mutable_calibration()->set_gyroscope(3);
      s.mutable_calibration()->set_accelerometer(3);
      s.mutable_calibration()->set_system(3);
      s.set_sys_status(5);
      (void)marker_->publish("imu", s);
      lastImuSent = now;
      nextImu_ = now + 10 * kNsPerMs;
      if (afterImu) afterImu(*this, now);
    }
    if (framesOn && now >= nextFrame_) {
      publishFrame(now, now);
      nextFrame_ = now + 33 * kNsPerMs;
    }
  }

 private:
  void publishFrame(TimeNs captureTime, TimeNs publishTime) {
    v1::CameraFrame f;
    stamp(f.mutable_header(), frameSeq_++, captureTime);
    f.mutable_header()->set_publish_time_ns(publishTime);
    f.mutable_header()->set_device_id("tracker-01");
    f.set_width(static_cast<uint32_t>(width_));
    f.set_height(static_cast<uint32_t>(height_));
    f.set_stride(static_cast<uint32_t>(width_));
    f.set_encoding(v1::PIXEL_ENCODING_GRAY8);
    f.set_data(std::string(image_.begin(), image_.end()));
    (void)tracker_->publish("frame", f);
  }
  void stamp(v1::Header* h, uint64_t seq, TimeNs now) {
    h->set_device_id(markerDeviceId);
    h->set_session_id(session);
    h->set_sequence(seq);
    h->set_capture_time_ns(now);
    h->set_publish_time_ns(now);
  }
  int width_, height_;
  std::optional<Publisher> marker_, tracker_;
  std::vector<uint8_t> image_;
  uint64_t imuSeq_ = 1, frameSeq_ = 1;
  TimeNs nextImu_ = 0, nextFrame_ = 0;
};

// What every process-level test's paonavd starts from: both fake devices,
// nav and command sockets on ephemeral loopback ports, its state under
// dir/state, an intrinsics file for the fake camera, and plaintext links
// (CURVE is tested in tests/common and tests/hil).
inline DaemonConfig fakeDevicesConfig(const FakeDevices& devices, const std::filesystem::path& dir, int width,
                                      int height) {
  DaemonConfig c;
  c.tracker = {devices.trackerEndpoint(), ""};
  c.marker = {devices.markerEndpoint(), ""};
  c.navEndpoint = "tcp://127.0.0.1:*";
  c.commandEndpoint = "tcp://127.0.0.1:*";
  c.stateDir = dir / "state";
  c.intrinsicsFile = writeIntrinsics(dir, width, height);
  c.security.mode = LinkSecurityMode::kPlaintext;
  return c;
}

}  // namespace paonav::daemon::test
