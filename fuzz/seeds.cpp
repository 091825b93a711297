// Writes the protobuf and state-file seeds of fuzz/corpus/ from real
// messages: frames encoded by the tracker's own encoders, IMU samples and
// health built by the marker's message functions, headers stamped by
// HeaderStamper, state files written by StateStore::save*. The TOML and
// YAML seeds are copies of the example configs (tools/dev fuzz seeds).
//   paonav-fuzz-seeds CORPUS_DIR
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/state_store.h"
#include "paonav/marker/marker_messages.h"
#include "paonav/tracker/encoder.h"
#include "paonav/v1/command.pb.h"
#include "paonav/v1/frame.pb.h"

using namespace paonav;

namespace {

std::filesystem::path g_out;

void put(const std::string& target, const std::string& name, const std::string& bytes) {
  const auto dir = g_out / target;
  std::filesystem::create_directories(dir);
  std::ofstream f(dir / name, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) {
    std::fprintf(stderr, "paonav-fuzz-seeds: cannot write %s\n", (dir / name).c_str());
    std::exit(1);
  }
}

// A textured test image: a gradient with a dark square (a marker-like edge).
std::vector<uint8_t> image(int w, int h) {
  std::vector<uint8_t> px(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const bool square = x > w / 3 && x < 2 * w / 3 && y > h / 3 && y < 2 * h / 3;
      px[static_cast<size_t>(y) * w + x] = square ? 20 : static_cast<uint8_t>(100 + (x + y) % 120);
    }
  return px;
}

void frames() {
  const ManualClock clock(1000 * kNsPerSec);
  HeaderStamper stamper("tracker-1", v1::DEVICE_ROLE_TRACKER, 42);
  auto enc = tracker::JpegEncoder::create();
  if (!enc.ok()) std::exit(1);
  struct Spec {
    const char* name;
    int w, h;
    bool jpeg;
    int quality;
  };
  for (const Spec& s : {Spec{"gray8_64x48", 64, 48, false, 0}, Spec{"jpeg_160x120_q65", 160, 120, true, 65},
                        Spec{"jpeg_64x48_q10", 64, 48, true, 10}, Spec{"jpeg_32x16_q95", 32, 16, true, 95}}) {
    const auto px = image(s.w, s.h);
    const tracker::GrayView view{px.data(), s.w, s.h, s.w};
    v1::CameraFrame f;
    stamper.stamp(f.mutable_header(), clock.now() - 5 * kNsPerMs, clock);
    f.set_width(static_cast<uint32_t>(s.w));
    f.set_height(static_cast<uint32_t>(s.h));
    f.set_stride(static_cast<uint32_t>(s.w));
    f.set_row_time_ns(15000);
    f.set_capture_row(static_cast<uint32_t>(s.h / 2));
    std::string data;
    if (s.jpeg) {
      if (!enc->encode(view, s.quality, &data).ok()) std::exit(1);
      f.set_encoding(v1::PIXEL_ENCODING_JPEG);
    } else {
      if (!tracker::encodeRaw(view, &data).ok()) std::exit(1);
      f.set_encoding(v1::PIXEL_ENCODING_GRAY8);
    }
    f.set_data(data);
    put("camera_frame_fuzz", s.name, f.SerializeAsString());
  }
}

void imu() {
  ManualClock clock(1000 * kNsPerSec);
  HeaderStamper stamper("marker-1", v1::DEVICE_ROLE_MARKER, 7);
  std::vector<std::string> still, turning;
  for (int i = 0; i < 8; ++i) {
    marker::bno055::Sample s;
    s.captureTimeNs = clock.now() - 3 * kNsPerMs;
    s.data.qRI = Quat(Eigen::AngleAxisd(0.02 * i, Vec3::UnitZ()));
    s.data.rawNorm = 1.0;
    s.data.angularRateI = Vec3(0, 0, 2.0);
    s.data.gravityI = Vec3(0, 0, 9.81);
    s.data.temperatureC = 31;
    s.data.calibration = {3, 3, 3, 1};
    s.fusionEpoch = i < 6 ? 1 : 2;
    v1::ImuSample m;
    marker::fillImuSample(s, &m);
    stamper.stamp(m.mutable_header(), s.captureTimeNs, clock);
    turning.push_back(m.SerializeAsString());
    m.mutable_angular_rate_i()->set_z(0);
    still.push_back(m.SerializeAsString());
    clock.advance(10 * kNsPerMs);
  }
  put("imu_sample_fuzz", "one_sample", still[0]);
  put("imu_sample_fuzz", "still_8", fuzz::joinMessages(still));
  put("imu_sample_fuzz", "turning_epoch_change_8", fuzz::joinMessages(turning));
}

void health() {
  ManualClock clock(1000 * kNsPerSec);
  HeaderStamper stamper("marker-1", v1::DEVICE_ROLE_MARKER, 7);
  std::vector<std::string> seq;
  for (auto state : {marker::bno055::DriverState::kReset, marker::bno055::DriverState::kStreaming}) {
    marker::HealthInputs in;
    in.state = state;
    in.calibrated = state == marker::bno055::DriverState::kStreaming;
    in.calibration = {3, 3, 3, 0};
    in.temperatureC = 30;
    in.rateHz = 99.5;
    in.uptimeS = 12;
    in.message = "streaming";
    in.counters = {{"samples", 1200}, {"i2c_errors", 1}};
    in.version = "0.1.0";
    v1::DeviceHealth h;
    marker::fillHealth(in, &h);
    stamper.stamp(h.mutable_header(), clock.now(), clock);
    seq.push_back(h.SerializeAsString());
    clock.advance(kNsPerSec);
  }
  put("device_health_fuzz", "one", seq[0]);
  put("device_health_fuzz", "two", fuzz::joinMessages(seq));
}

void commands() {
  ManualClock clock(1000 * kNsPerSec);
  HeaderStamper stamper("cli", v1::DEVICE_ROLE_CLIENT, 9);
  std::map<std::string, v1::Command> c;
  c["status"].mutable_status();
  c["calibrate_start"].mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_START);
  c["calibrate_progress"].mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_PROGRESS);
  c["calibrate_solve"].mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_SOLVE);
  c["calibrate_solve"].mutable_calibrate()->set_min_pairs(3);
  c["calibrate_cancel"].mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_CANCEL);
  c["register_app"].mutable_register_app()->set_window_s(1.0);
  auto* t = c["track_left_native"].mutable_track();
  t->set_side(v1::HIP_SIDE_LEFT);
  t->set_has_native(true);
  t->set_native_inclination_deg(50);
  t->set_native_anteversion_deg(10);
  c["reset_all"].mutable_reset()->set_scope(v1::RESET_SCOPE_ALL);
  c["reset_tracking_force"].mutable_reset()->set_scope(v1::RESET_SCOPE_TRACKING);
  c["reset_tracking_force"].set_force(true);
  c["set_target"].mutable_set_target()->set_inclination_deg(40);
  c["set_target"].mutable_set_target()->set_anteversion_deg(15);
  c["set_target_clear"].mutable_set_target()->set_clear(true);
  std::vector<std::string> all;
  uint64_t id = 1;
  for (auto& [name, cmd] : c) {
    stamper.stamp(cmd.mutable_header(), clock.now(), clock);
    cmd.set_request_id(id++);
    put("command_fuzz", name, fuzz::joinMessages({cmd.SerializeAsString()}));
    all.push_back(cmd.SerializeAsString());
  }
  put("command_fuzz", "workflow_sequence", fuzz::joinMessages(all));
}

// The files StateStore::save* writes, as the raw seed (first byte 0..2: the
// tag fails under the fuzzer's own key) and as the signed seed (4..6).
void stateFiles() {
  std::map<std::string, std::string> written;
  daemon::StateOptions so;
  so.unixNow = [] { return int64_t{1800000000}; };
  so.bootId = "fuzz";
  so.writeFile = [&](const std::filesystem::path& p, std::string_view text) {
    written[p.filename().string()] = std::string(text);
    return okStatus();
  };
  auto store = daemon::StateStore::open(fuzz::scratchDir() / "seed-state", so);
  if (!store.ok()) std::exit(1);
  const Quat q(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()));
  v1::CalibrationRecord cal;
  toProto(q, cal.mutable_result()->mutable_q_a_i());
  cal.mutable_result()->set_marker_id("7");
  cal.mutable_result()->set_residual_deg(0.3);
  cal.mutable_result()->set_pairs(12);
  cal.set_created_unix_s(1799990000);
  v1::RegistrationRecord reg;
  toProto(q.conjugate(), reg.mutable_result()->mutable_q_r_p());
  reg.set_marker_id("7");
  reg.set_created_unix_s(1799990100);
  reg.set_calibration_digest(daemon::StateStore::digest(cal));
  v1::TrackingReferenceRecord trk;
  trk.set_side(v1::HIP_SIDE_RIGHT);
  trk.set_native_inclination_deg(52);
  trk.set_native_anteversion_deg(12);
  toProto(q, trk.mutable_q_c_p());
  toProto(q.conjugate(), trk.mutable_q_a_p());
  toProto(q * q, trk.mutable_q_c_a_t0());
  trk.set_marker_id("7");
  trk.set_created_unix_s(1799995000);
  trk.set_has_target(true);
  trk.mutable_target_radiographic()->set_inclination_deg(40);
  trk.mutable_target_radiographic()->set_anteversion_deg(15);
  trk.set_calibration_digest(daemon::StateStore::digest(cal));
  trk.set_registration_digest(daemon::StateStore::digest(reg));
  trk.set_host_boot_id("fuzz");
  if (!store->saveCalibration(cal).ok() || !store->saveRegistration(reg).ok() ||
      !store->saveTracking(trk).ok())
    std::exit(1);
  const std::pair<const char*, char> files[] = {
      {"marker-7.json", 0}, {"registration.json", 1}, {"tracking.json", 2}};
  for (const auto& [file, which] : files) {
    const std::string& text = written.at(file);
    put("state_file_fuzz", std::string("raw_") + file, std::string(1, which) + text);
    put("state_file_fuzz", std::string("signed_") + file,
        std::string(1, static_cast<char>(which | 4)) + text);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr,
                 "usage: paonav-fuzz-seeds CORPUS_DIR\n"
                 "Writes the protobuf and state-file seeds (camera_frame_fuzz, imu_sample_fuzz,\n"
                 "device_health_fuzz, command_fuzz, state_file_fuzz) under CORPUS_DIR.\n");
    return 2;
  }
  g_out = argv[1];
  frames();
  imu();
  health();
  commands();
  stateFiles();
  return 0;
}
