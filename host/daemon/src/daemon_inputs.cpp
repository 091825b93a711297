// paonavd's device side of the loop: what arrives from the tracker and the
// marker, through the one input guard per link (DeviceLink::admit), into the
// workflow; and what the inputs say about liveness (inputCondition). The
// runtime, sockets, commands and publishing are in daemon.cpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "paonav/common/log.h"
#include "paonav/daemon/daemon.h"
#include "paonav/daemon/frame_content.h"
#include "paonav/daemon/frame_timing.h"
#include "paonav/daemon/nav_detection.h"
#include "paonav/v1/command.pb.h"
#include "paonav/v1/frame.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/imu.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::daemon {
namespace {

constexpr size_t kMaxCommandBytes = 64 * 1024;  // the marker's button command
constexpr size_t kMaxHealthBytes = 64 * 1024;
constexpr TimeNs kMaxClockStepNs = 5 * kNsPerMs;
constexpr size_t kMaxReasonBytes = 300;  // of one reason in the nav state (a device's health text is up to 64 KiB)

std::string msText(double ms) {
  std::ostringstream o;
  o << static_cast<long long>(std::lround(ms)) << " ms";
  return o.str();
}

}  // namespace

void Daemon::inputSecurityEvent(const std::string& kind, const DeviceLink& link, const std::string& reason, TimeNs now) {
  uint64_t suppressed = 0;
  if (!securityLimiter_.allow(kind + "/" + link.name(), now, &suppressed)) {
    ++counters_.securityEventsSuppressed;
    return;
  }
  ++counters_.securityEvents;
  AuditFields f{{"device", link.name()}, {"device_id", link.deviceId()}, {"reason", reason}};
  if (suppressed > 0) f.emplace_back("suppressed", std::to_string(suppressed));
  securityEvent(kind, f);
}

void Daemon::updatePins(TimeNs now) {
  const bool tracking = workflow_->tracking();
  for (DeviceLink* l : {&trackerLink_, &markerLink_}) {
    if (tracking && !l->pinned()) {
      l->pin();
    } else if (!tracking && l->pinned()) {
      // The surgeon reset tracking: whoever talks now is adopted at its next
      // sample (logged as a restart), and any alarm is over.
      if (!l->alarm().empty()) inputSecurityEvent("identity_alarm_cleared", *l, l->alarm() + "; tracking was reset", now);
      l->unpin();
    }
  }
}

bool Daemon::admitted(DeviceLink& link, ClockSync& clock, const Admission& a, TimeNs now) {
  if (a.verdict == LinkVerdict::kRestarted) {
    PAONAV_LOG(kWarn, link.name()) << link.name() << " restarted (new session): re-synchronising its clock";
    inputSecurityEvent(a.eventKind, link, a.reason, now);
    return true;
  }
  if (a.accepted()) return true;
  if (a.verdict == LinkVerdict::kIdentityChanged) {
    inputSecurityEvent(a.eventKind, link, link.alarm(), now);
  } else {
    inputSecurityEvent(a.eventKind, link, a.reason, now);
    // Without clock probes the offset is a one-way bound taken from the data
    // itself; a run of refused timestamps may mean the bound was set by a
    // bad first sample: learn it again.
    if (a.eventKind == "timestamp_rejected" && link.rejectedInARow() && !clock.estimate().fromProbes) clock.reset();
  }
  return false;
}

InputCondition Daemon::inputCondition(TimeNs now) const {
  InputCondition c;
  std::vector<std::string> reasons;
  const TimeNs timeout = msToNs(config_.staleTimeoutMs);
  for (const DeviceLink* l : {&trackerLink_, &markerLink_}) {
    if (!l->alarm().empty()) {
      c.alarm = true;
      reasons.push_back(l->alarm());
      c.alarmText += (c.alarmText.empty() ? "" : "; ") + escapeForLog(l->alarm(), kMaxReasonBytes);
    }
  }
  for (const DeviceLink* l : {&trackerLink_, &markerLink_}) {
    if (l->healthLevel() == v1::HEALTH_LEVEL_FAULT) {
      c.fault = true;
      reasons.push_back(l->name() + " fault" + (l->healthMessage().empty() ? "" : ": " + l->healthMessage()));
    }
  }
  if (lastImuSysError_ != 0) {
    c.fault = true;
    reasons.push_back("marker IMU reports SYS_ERR " + std::to_string(lastImuSysError_));
  }
  if (!c.fault) {
    for (const DeviceLink* l : {&trackerLink_, &markerLink_}) {
      const bool stale = l->stale(now, timeout);
      if (l->rejectedTooOften()) {
        c.untrusted = true;
        reasons.push_back(l->rejectionText());
      } else if (stale) {
        // A failed handshake says why the link is silent better than its age does.
        const std::string& problem = l->transportProblem(LinkSocket::kData);
        std::string r = !problem.empty() ? problem
                        : l->everHeard() ? l->name() + " silent for " + msText(l->lastDataAgeMs(now))
                                         : "no data from the " + l->name() + " yet";
        if (l->rejectedRun() > 0) r += " (" + std::to_string(l->rejectedRun()) + " rejected: " + l->lastRejectReason() + ")";
        reasons.push_back(r);
      }
      if (stale) c.stale = true;
    }
    if (imuFreeze_.frozen()) {
      c.untrusted = true;
      reasons.push_back(imuFreeze_.reason());
    }
  }
  // Reasons quote what devices sent (a health message, an id): escaped and
  // bounded, so a device cannot write control bytes to a client's terminal.
  for (size_t i = 0; i < reasons.size(); ++i) c.reason += (i ? "; " : "") + escapeForLog(reasons[i], kMaxReasonBytes);
  return c;
}

void Daemon::onImuMessage(const std::string& payload, TimeNs now) {
  ++counters_.imuReceived;
  v1::ImuSample s;
  if (auto st = parseMessage(payload, &s, config_.maxImuBytes); !st.ok()) {
    markerLink_.reject("malformed or oversized IMU message");
    ++counters_.imuRejected;
    inputSecurityEvent("malformed_message", markerLink_, "imu: " + st.error().message, now);
    return;
  }
  auto q = fromProto(s.q_r_i());
  auto w = fromProto(s.angular_rate_i());
  if (!q.ok() || !w.ok()) {
    markerLink_.reject("invalid IMU content");
    ++counters_.imuRejected;
    inputSecurityEvent("malformed_message", markerLink_, "imu: " + (!q.ok() ? q.error().message : w.error().message), now);
    return;
  }
  updatePins(now);
  // A restarted device has a new clock: learn it from this sample.
  if (markerLink_.restartsWith(s.header())) markerClock_.reset();
  // The capture time on the host clock with the offset known so far: the
  // sample must not move the offset (or anything else) before it is admitted.
  if (!markerClock_.estimate().valid) markerClock_.observeOneWay(s.header().publish_time_ns(), now);
  const TimeNs capture = markerClock_.toHost(s.header().capture_time_ns());
  const Admission a = markerLink_.admit("imu", s.header(), capture, now);
  if (!admitted(markerLink_, markerClock_, a, now)) {
    ++counters_.imuRejected;
    return;
  }
  markerClock_.observeOneWay(s.header().publish_time_ns(), now);
  // A restart or a new fusion epoch re-zeroes the IMU reference.
  // Compared with the last epoch reported (not 0): an epoch that stops being
  // reported is a change (it cannot vouch for its samples any more), and so
  // is a new one after such a gap (3 -> 0 -> 4 must not pass as "first report").
  const uint32_t epoch = s.fusion_epoch();
  const bool restarted = a.verdict == LinkVerdict::kRestarted;
  const bool epochChanged = epoch != imuEpochLast_ && (epoch == 0 || (imuEpoch_ != 0 && epoch != imuEpoch_));
  if (restarted || epochChanged) {
    ++counters_.imuEpochChanges;
    workflow_->onImuEpochChange(restarted    ? "marker restarted"
                                : epoch == 0 ? "IMU fusion epoch no longer reported (was " + std::to_string(imuEpoch_) + ")"
                                             : "IMU fusion epoch changed (" + std::to_string(imuEpoch_) + " -> " +
                                                   std::to_string(epoch) + ")");
    lastImuHost_ = -1;  // the buffer was cleared: no ordering against the old epoch
    imuFreeze_.reset();
  }
  if (epoch != 0 || restarted) imuEpoch_ = epoch;
  imuEpochLast_ = epoch;
  host::ImuMeasurement m;
  m.t = markerClock_.toHost(s.header().capture_time_ns());
  // A better clock probe can move the offset by a few microseconds; a sample
  // that is in sequence must not be lost for that: keep host times increasing.
  if (lastImuHost_ >= 0 && m.t <= lastImuHost_ && lastImuHost_ - m.t < kMaxClockStepNs) {
    m.t = lastImuHost_ + 1000;
    ++counters_.imuTimeNudged;
  }
  m.qRI = *q;
  m.angularRateI = *w;
  m.calibSys = static_cast<int>(s.calibration().system());
  m.calibGyro = static_cast<int>(s.calibration().gyroscope());
  m.calibAccel = static_cast<int>(s.calibration().accelerometer());
  m.calibMag = static_cast<int>(s.calibration().magnetometer());
  lastImuSysError_ = s.sys_error();
  if (auto st = workflow_->onImu(m); !st.ok()) {
    // Out of order on the host clock (e.g. right after a clock re-sync): counted, not used.
    markerLink_.reject("refused by the pipeline: " + st.error().message);
    ++counters_.imuRejected;
    PAONAV_LOG(kDebug, "marker") << "imu sample refused: " << st.error().describe();
    return;
  }
  markerLink_.accepted(now);
  std::optional<Vec3> gravity;
  if (s.has_gravity_i()) {
    if (auto g = fromProto(s.gravity_i()); g.ok()) gravity = *g;
  }
  imuFreeze_.add(m.t, *q, *w, gravity);
  lastImuHost_ = m.t;
  lastImuReceived_ = now;
  publishNav(m.t, now);
}

void Daemon::onUnreadable(DeviceLink& link, const std::string& error, TimeNs now) {
  record(v1::RECORD_KIND_INPUT_UNREADABLE, link.name(), error, {}, now);
  link.reject();  // not [topic, payload]
  if (&link == &trackerLink_) ++counters_.framesRejected;
  inputSecurityEvent("malformed_message", link, error, now);
}

void Daemon::drainMarker(TimeNs now) {
  for (;;) {
    auto r = markerSub_->receive(0);
    if (!r.ok()) {
      onUnreadable(markerLink_, r.error().message, now);
      continue;
    }
    if (!*r) break;
    record(v1::RECORD_KIND_INPUT, "marker", (**r).topic, (**r).payload, now);
    onMarkerMessage(**r, now);
  }
}

void Daemon::onMarkerMessage(const Message& msg, TimeNs now) {
  if (msg.topic == "imu") {
    onImuMessage(msg.payload, now);
  } else if (msg.topic == "health") {
    v1::DeviceHealth h;
    if (!parseMessage(msg.payload, &h, kMaxHealthBytes).ok()) {
      markerLink_.reject();
      inputSecurityEvent("malformed_message", markerLink_, "health message not parsed", now);
      return;
    }
    if (markerLink_.observe("health", h.header(), now, false) == LinkVerdict::kAccepted) markerLink_.setHealth(h, now);
  } else if (msg.topic == "command") {
    v1::Command c;
    if (!parseMessage(msg.payload, &c, kMaxCommandBytes).ok()) {
      markerLink_.reject();
      inputSecurityEvent("malformed_message", markerLink_, "command message not parsed", now);
      return;
    }
    if (markerLink_.observe("command", c.header(), now, false) != LinkVerdict::kAccepted) return;
    if (!c.has_register_app()) {
      // The marker's button only ever asks for registration.
      markerLink_.reject();
      PAONAV_LOG(kWarn, "marker") << "ignored a marker command that is not register_app";
      return;
    }
    ++counters_.buttonCommands;
    // The button asks for a plain registration and nothing more: the
    // workflow gets a command built here, so nothing else the marker's
    // message carries (force, a window, another request) is honoured;
    // while tracking it is refused as a command without --force is.
    v1::Command button;
    *button.mutable_header() = c.header();
    button.set_request_id(c.request_id());
    button.mutable_register_app();
    const auto before = workflow_->auditState();
    const auto reply = workflow_->handle(button, inputCondition(now));
    PAONAV_LOG(kInfo, "marker") << "button: register_app -> " << v1::ReplyCode_Name(reply.code()) << ": " << reply.message();
    // The marker's own link, authenticated (when CURVE is on) by its pinned
    // key; the command as received, so a force it carried is on record.
    auditCommand(c, CommandOrigin{"", config_.marker.data}, "marker_button", reply, before, workflow_->auditState());
  } else {
    markerLink_.reject();
    inputSecurityEvent("malformed_message", markerLink_, "unknown topic", now);
  }
}

void Daemon::drainTracker(TimeNs now) {
  std::optional<Message> newest;
  for (;;) {
    auto r = trackerSub_->receive(0);
    if (!r.ok()) {
      onUnreadable(trackerLink_, r.error().message, now);
      continue;
    }
    if (!*r) break;
    Message& msg = **r;
    if (msg.topic == "frame") {
      ++counters_.framesReceived;
      if (newest) {
        ++counters_.framesSuperseded;
        record(v1::RECORD_KIND_FRAME_SUPERSEDED, "tracker", newest->topic, newest->payload, now);
      }
      newest = std::move(msg);
    } else {
      record(v1::RECORD_KIND_INPUT, "tracker", msg.topic, msg.payload, now);
      onTrackerMessage(msg, now);
    }
  }
  if (newest) {
    record(v1::RECORD_KIND_INPUT, "tracker", newest->topic, newest->payload, now);
    processFrame(*newest, now);
  }
}

void Daemon::onTrackerMessage(const Message& msg, TimeNs now) {
  if (msg.topic == "health") {
    v1::DeviceHealth h;
    if (!parseMessage(msg.payload, &h, kMaxHealthBytes).ok()) {
      trackerLink_.reject();
      inputSecurityEvent("malformed_message", trackerLink_, "health message not parsed", now);
      return;
    }
    if (trackerLink_.observe("health", h.header(), now, false) == LinkVerdict::kAccepted) trackerLink_.setHealth(h, now);
  } else {
    trackerLink_.reject();
    inputSecurityEvent("malformed_message", trackerLink_, "unknown topic", now);
  }
}

void Daemon::processFrame(const Message& m, TimeNs now) {
  v1::CameraFrame f;
  if (auto st = parseMessage(m.payload, &f, config_.maxFrameBytes); !st.ok()) {
    trackerLink_.reject("malformed or oversized frame");
    ++counters_.framesRejected;
    inputSecurityEvent("malformed_message", trackerLink_, "frame: " + st.error().message, now);
    return;
  }
  // Content checks first: a frame that lies about itself must not move the
  // link's sequence or liveness.
  if (auto st = checkFrameHeader(f, jpeg_); !st.ok()) {
    trackerLink_.reject(st.error().message);
    ++counters_.framesRejected;
    inputSecurityEvent("malformed_message", trackerLink_, st.error().message, now);
    return;
  }
  updatePins(now);
  if (trackerLink_.restartsWith(f.header())) trackerClock_.reset();
  if (!trackerClock_.estimate().valid) trackerClock_.observeOneWay(f.header().publish_time_ns(), now);
  const Admission a = trackerLink_.admit("frame", f.header(), trackerClock_.toHost(f.header().capture_time_ns()), now);
  if (!admitted(trackerLink_, trackerClock_, a, now)) {
    if (now - trackerClock_.toHost(f.header().capture_time_ns()) > msToNs(config_.maxFrameAgeMs)) ++counters_.framesStale;
    else ++counters_.framesRejected;
    return;
  }
  trackerClock_.observeOneWay(f.header().publish_time_ns(), now);
  TimeNs t = trackerClock_.toHost(f.header().capture_time_ns());
  // As for the IMU: a refined offset must not make an in-sequence frame look
  // older than the previous one.
  if (lastFrameHost_ >= 0 && t < lastFrameHost_ && lastFrameHost_ - t < kMaxClockStepNs) t = lastFrameHost_;
  // Rolling shutter: the time of the rows where the marker is expected.
  t = markerRowTime(t, {f.row_time_ns(), f.capture_row(), static_cast<int>(f.height())}, lastMarkerRow_);
  const auto& intr = pipeline_->options().intrinsics;
  // The camera's size, from the header (checked against the content above),
  // before a JPEG is decoded: a frame of another size costs no decoding.
  const int width = static_cast<int>(f.width()), height = static_cast<int>(f.height());
  if (width != intr.width || height != intr.height) {
    const std::string size = std::to_string(width) + "x" + std::to_string(height);
    if (workflow_->tracking()) {
      // A new pipeline would start from a reset filter in the middle of
      // tracking, and another sensor mode is another camera: refused.
      const std::string why = "frame size " + size + " changed during tracking (tracking at " +
                              std::to_string(intr.width) + "x" + std::to_string(intr.height) + ")";
      trackerLink_.reject(why);
      ++counters_.framesRejected;
      ++counters_.framesSizeRefused;
      if (size != lastRefusedSize_) {
        PAONAV_LOG(kError, "camera") << "frame refused: " << why;
      }
      lastRefusedSize_ = size;
      return;
    }
    if (auto st = rebuildPipeline(width, height); !st.ok()) {
      trackerLink_.reject("frame size " + size + " refused: " + st.error().message);
      ++counters_.framesRejected;
      if (size != lastRefusedSize_) {
        PAONAV_LOG(kError, "camera") << "frame refused: " << st.error().message;
      }
      lastRefusedSize_ = size;
      return;
    }
  }
  const auto wallStart = std::chrono::steady_clock::now();
  host::FrameInput in;
  in.t = t;
  auto image = frameImage(f, &jpeg_, &image_);
  if (!image.ok()) {
    trackerLink_.reject(image.error().message);
    ++counters_.framesRejected;
    PAONAV_LOG(kDebug, "tracker") << image.error().describe();
    return;
  }
  in.image = *image;
  auto r = workflow_->onFrame(in);
  if (!r.ok()) {
    trackerLink_.reject("refused by the pipeline: " + r.error().message);
    ++counters_.framesRejected;
    PAONAV_LOG(kDebug, "tracker") << "frame refused by the pipeline: " << r.error().describe();
    return;
  }
  trackerLink_.accepted(now);
  lastRefusedSize_.clear();
  ++counters_.framesProcessed;
  if (igtl_ && r->found && r->poseValid) igtl_->offerMarkerPose(t, r->cameraMarker);
  lastFrameHost_ = t;
  if (r->found) {
    lastMarkerRow_ = (r->corners[0].y() + r->corners[1].y() + r->corners[2].y() + r->corners[3].y()) / 4.0;
  } else {
    lastMarkerRow_.reset();
  }
  lastDetectionMode_ = host::detectionModeName(r->mode);
  lastDetection_ = navDetection(f.header(), t, *r, pipeline_->options().intrinsics, pipeline_->options().markerSizeM);
  lastFrameProcessingMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wallStart).count();
  // The frame's correction goes out now rather than with the next IMU
  // sample (up to one IMU period later), at the newest time the IMU covers.
  // `now` is the frame's receive time, the loop's: a replay feeds the same
  // time and so reproduces this state exactly (DESIGN §8).
  publishNav(std::max(t, lastImuHost_), now);
}


}  // namespace paonav::daemon
