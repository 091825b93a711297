#include "export.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "paonav/common/proto_util.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/imu.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::record {
namespace {

bool isJson(const std::string& path) { return path.size() >= 5 && path.substr(path.size() - 5) == ".json"; }

// One output table: CSV rows, or a JSON array of {"receive_time_ns", "message"}.
class Table {
 public:
  static Result<std::unique_ptr<Table>> open(const std::string& path, const std::string& csvHeader) {
    auto t = std::unique_ptr<Table>(new Table);
    t->json_ = isJson(path);
    std::error_code ec;
    if (const auto dir = std::filesystem::path(path).parent_path(); !dir.empty()) std::filesystem::create_directories(dir, ec);
    t->out_.open(path, std::ios::binary | std::ios::trunc);
    if (!t->out_) return Error(ErrorCode::kIo, "cannot write " + path);
    t->out_ << (t->json_ ? "[\n" : csvHeader + "\n");
    t->out_.precision(17);
    return t;
  }
  bool json() const { return json_; }
  void jsonRow(TimeNs received, const google::protobuf::Message& m) {
    auto text = toJson(m, false);
    out_ << (rows_++ ? ",\n" : "") << "{\"receive_time_ns\": " << received << ", \"message\": " << (text.ok() ? *text : "null") << "}";
  }
  std::ostream& csv() {
    ++rows_;
    return out_;
  }
  Status close(const std::string& path) {
    if (json_) out_ << "\n]\n";
    out_.close();
    if (!out_) return Error(ErrorCode::kIo, "writing " + path + " failed");
    return okStatus();
  }

 private:
  Table() = default;
  std::ofstream out_;
  bool json_ = false;
  uint64_t rows_ = 0;
};

std::string csvText(const std::string& s) {
  std::string o = "\"";
  for (char c : s) o += c == '"' ? std::string("\"\"") : std::string(1, c);
  return o + "\"";
}

Status writeFrame(const std::filesystem::path& dir, uint64_t index, const v1::CameraFrame& f, std::ofstream& indexCsv,
                  TimeNs received) {
  char name[32];
  const bool jpeg = f.encoding() == v1::PIXEL_ENCODING_JPEG;
  std::snprintf(name, sizeof name, "frame-%06llu.%s", static_cast<unsigned long long>(index), jpeg ? "jpg" : "pgm");
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  if (!out) return Error(ErrorCode::kIo, "cannot write " + (dir / name).string());
  if (jpeg) {
    out << f.data();
  } else {
    out << "P5\n" << f.width() << " " << f.height() << "\n255\n";
    for (uint32_t y = 0; y < f.height(); ++y) out.write(f.data().data() + static_cast<size_t>(y) * f.stride(), f.width());
  }
  if (!out) return Error(ErrorCode::kIo, "writing " + (dir / name).string() + " failed");
  indexCsv << name << "," << received << "," << f.header().capture_time_ns() << "," << f.header().sequence() << "\n";
  return okStatus();
}

}  // namespace

Result<ExportCounts> exportRecording(RecordingSet& set, const ExportOptions& o) {
  std::unique_ptr<Table> nav, imu;
  if (!o.navFile.empty()) {
    PAONAV_ASSIGN_OR_RETURN(nav, Table::open(o.navFile, "receive_time_ns,capture_time_ns,sequence,mode,live,"
                                                        "inclination_deg,anteversion_deg,delta_inclination_deg,"
                                                        "delta_anteversion_deg,fragment_rotation_deg,reason"));
  }
  if (!o.imuFile.empty()) {
    PAONAV_ASSIGN_OR_RETURN(imu, Table::open(o.imuFile, "receive_time_ns,capture_time_ns,sequence,qw,qx,qy,qz,"
                                                        "wx_rad_s,wy_rad_s,wz_rad_s,calib_sys,calib_gyro,calib_accel,"
                                                        "calib_mag,fusion_epoch"));
  }
  std::ofstream frameIndex;
  if (!o.framesDir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.framesDir, ec);
    frameIndex.open(std::filesystem::path(o.framesDir) / "index.csv", std::ios::trunc);
    if (ec || !frameIndex) return Error(ErrorCode::kIo, "cannot write frames to " + o.framesDir);
    frameIndex << "file,receive_time_ns,capture_time_ns,sequence\n";
  }
  ExportCounts n;
  v1::RecordEnvelope e;
  for (;;) {
    PAONAV_ASSIGN_OR_RETURN(bool more, set.next(&e));
    if (!more) break;
    const TimeNs t = e.receive_time_ns();
    if (nav && e.kind() == v1::RECORD_KIND_NAV) {
      v1::NavState s;
      if (!s.ParseFromString(e.payload())) {
        ++n.unparsable;
        continue;
      }
      ++n.nav;
      if (nav->json()) {
        nav->jsonRow(t, s);
      } else {
        const auto& r = s.current().radiographic();
        nav->csv() << t << "," << s.header().capture_time_ns() << "," << s.header().sequence() << ","
                   << v1::NavMode_Name(s.mode()) << "," << (s.live() ? 1 : 0) << "," << r.inclination_deg() << ","
                   << r.anteversion_deg() << "," << s.delta_radiographic().inclination_deg() << ","
                   << s.delta_radiographic().anteversion_deg() << "," << s.fragment_rotation_deg() << "," << csvText(s.reason())
                   << "\n";
      }
    } else if (imu && e.kind() == v1::RECORD_KIND_INPUT && e.source() == "marker" && e.topic() == "imu") {
      v1::ImuSample s;
      if (!s.ParseFromString(e.payload())) {
        ++n.unparsable;
        continue;
      }
      ++n.imu;
      if (imu->json()) {
        imu->jsonRow(t, s);
      } else {
        const auto& q = s.q_r_i();
        const auto& w = s.angular_rate_i();
        const auto& c = s.calibration();
        imu->csv() << t << "," << s.header().capture_time_ns() << "," << s.header().sequence() << "," << q.w() << "," << q.x()
                   << "," << q.y() << "," << q.z() << "," << w.x() << "," << w.y() << "," << w.z() << "," << c.system() << ","
                   << c.gyroscope() << "," << c.accelerometer() << "," << c.magnetometer() << "," << s.fusion_epoch() << "\n";
      }
    } else if (frameIndex.is_open() && e.source() == "tracker" && e.topic() == "frame" &&
               (e.kind() == v1::RECORD_KIND_INPUT || e.kind() == v1::RECORD_KIND_FRAME_SUPERSEDED)) {
      v1::CameraFrame f;
      if (!f.ParseFromString(e.payload()) || f.width() == 0 || f.height() == 0 ||
          (f.encoding() != v1::PIXEL_ENCODING_JPEG && (f.encoding() != v1::PIXEL_ENCODING_GRAY8 || f.stride() < f.width() ||
                                                       f.data().size() < static_cast<size_t>(f.stride()) * f.height()))) {
        ++n.unparsable;
        continue;
      }
      PAONAV_TRY(writeFrame(o.framesDir, ++n.frames, f, frameIndex, t));
    }
  }
  if (nav) PAONAV_TRY(nav->close(o.navFile));
  if (imu) PAONAV_TRY(imu->close(o.imuFile));
  return n;
}

}  // namespace paonav::record
