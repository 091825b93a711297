// paonavd's session recording and its replay (DESIGN §8): the header that
// names what was in force, one envelope per event the loop handled, and the
// replay daemon that feeds those events back to the same handlers.
#include <fstream>
#include <tuple>
#include <sstream>

#include "paonav/common/log.h"
#include "paonav/daemon/daemon.h"

#ifndef PAONAV_VERSION
#define PAONAV_VERSION "0"
#endif

namespace paonav::daemon {
namespace {

Result<std::string> readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(ErrorCode::kNotFound, "cannot read " + path.string());
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

}  // namespace

void Daemon::startRecording() {
  if (!config_.recording.enabled) {
    PAONAV_LOG(kInfo, "recording") << "off (recording.enabled = false)";
    return;
  }
  v1::RecordingHeader h;
  h.set_created_by(std::string("paonavd ") + PAONAV_VERSION);
  h.set_software_version(PAONAV_VERSION);
  h.set_config_toml(processingConfigToml(config_));
  h.set_host_session_id(sessionId_);
  if (auto yaml = readText(config_.intrinsicsFile); yaml.ok()) h.set_intrinsics_yaml(*yaml);
  if (const auto& r = workflow_->calibrationRecord()) *h.mutable_calibration() = *r;
  if (const auto& r = workflow_->registrationRecord()) *h.mutable_registration() = *r;
  if (const auto& r = workflow_->trackingRecord()) *h.mutable_tracking() = *r;
  h.set_start_time_ns(clock_.now());
  h.set_tracker_encrypted(encrypted_.tracker);
  h.set_marker_encrypted(encrypted_.marker);
  h.set_nav_encrypted(encrypted_.nav);
  h.set_command_encrypted(encrypted_.command);
  RecordingOptions o;
  o.directory = config_.recording.directory.empty() ? config_.stateDir / "recordings" : config_.recording.directory;
  o.maxBytes = static_cast<uint64_t>(config_.recording.maxBytes);
  o.fsyncIntervalMs = config_.recording.fsyncIntervalMs;
  o.keep = config_.recording.keep;
  recorder_ = std::make_unique<RecordingWriter>(o, std::move(h));
}

void Daemon::record(v1::RecordKind kind, std::string_view source, std::string_view topic, std::string_view payload,
                    TimeNs now) {
  if (!recorder_) return;
  v1::RecordEnvelope e;
  e.set_kind(kind);
  e.set_receive_time_ns(now);
  e.set_source(std::string(source));
  e.set_topic(std::string(topic));
  e.set_payload(std::string(payload));
  recorder_->append(e);
}

void Daemon::checkRecording() {
  if (!recorder_) return;
  std::string p = recorder_->problem();
  if (p == recordingProblem_) return;
  if (!p.empty()) {
    // Lost records are lost evidence: the audit trail says when and why.
    const auto c = recorder_->counters();
    securityEvent("recording_failed", {{"reason", p}, {"dropped", std::to_string(c.dropped)}});
  } else {
    PAONAV_LOG(kInfo, "recording") << "recording again (" << recorder_->counters().dropped << " records lost in all)";
  }
  recordingProblem_ = std::move(p);
}

void Daemon::applyProbes(TimeNs now) {
  for (auto [inbox, sync, name] : {std::tuple{&trackerProbes_, &trackerClock_, "tracker"},
                                   std::tuple{&markerProbes_, &markerClock_, "marker"}}) {
    for (const ProbeResult& r : inbox->take()) {
      if (recorder_) {
        v1::RecordEnvelope e;
        e.set_kind(r.timeout ? v1::RECORD_KIND_CLOCK_TIMEOUT : v1::RECORD_KIND_CLOCK_PROBE);
        e.set_receive_time_ns(now);
        e.set_source(name);
        e.set_topic("clock");
        auto* p = e.mutable_probe();
        p->set_host_send_ns(r.t1);
        p->set_device_receive_ns(r.t2);
        p->set_device_send_ns(r.t3);
        p->set_host_receive_ns(r.t4);
        p->set_device_session_id(r.sessionId);
        recorder_->append(e);
      }
      applyProbe(*sync, r);
    }
  }
}

Result<std::unique_ptr<Daemon>> Daemon::createReplay(DaemonConfig config, const v1::RecordingHeader& header,
                                                     const Clock& clock, ReplayObserver observer) {
  config.recording.enabled = false;
  config.igtl.enabled = false;
  // The recording restored this state: its boot and age were checked then.
  config.sameBootOnly = false;
  if (config.auditFile.empty()) config.auditFile = config.stateDir / "audit.jsonl";
  std::unique_ptr<Daemon> d(new Daemon(std::move(config), {}, clock));
  d->replay_ = std::move(observer);
  const int64_t created = header.created_unix_s();
  d->unixNow_ = [created] { return created; };
  d->sessionId_ = header.host_session_id();
  d->navStamper_ = HeaderStamper(d->config_.deviceId, v1::DEVICE_ROLE_HOST, d->sessionId_);
  d->healthStamper_ = HeaderStamper(d->config_.deviceId, v1::DEVICE_ROLE_HOST, d->sessionId_);
  d->encrypted_ = {header.tracker_encrypted(), header.marker_encrypted(), header.nav_encrypted(), header.command_encrypted()};
  {
    // The recorded state, signed with this scratch directory's own key, so the
    // workflow restores it through the same checks as at the recorded start.
    StateOptions so;
    so.markerId = std::to_string(d->config_.markerId);
    so.unixNow = d->unixNow_;
    auto store = StateStore::open(d->config_.stateDir, so);
    if (!store.ok()) return store.error().wrap("replay state directory");
    if (header.has_calibration()) PAONAV_TRY(store->saveCalibration(header.calibration()));
    if (header.has_registration()) PAONAV_TRY(store->saveRegistration(header.registration()));
    if (header.has_tracking()) PAONAV_TRY(store->saveTracking(header.tracking()));
  }
  PAONAV_TRY(d->initCore());
  d->started_ = header.start_time_ns();
  return d;
}

void Daemon::feed(const v1::RecordEnvelope& e) {
  const TimeNs now = e.receive_time_ns();
  DeviceLink& link = e.source() == "tracker" ? trackerLink_ : markerLink_;
  switch (e.kind()) {
    case v1::RECORD_KIND_INPUT:
      if (e.source() == "marker") {
        onMarkerMessage({e.topic(), e.payload()}, now);
      } else if (e.topic() == "frame") {
        ++counters_.framesReceived;
        processFrame({e.topic(), e.payload()}, now);
      } else {
        onTrackerMessage({e.topic(), e.payload()}, now);
      }
      break;
    case v1::RECORD_KIND_INPUT_UNREADABLE:
      onUnreadable(link, e.topic(), now);
      break;
    case v1::RECORD_KIND_FRAME_SUPERSEDED:
      ++counters_.framesReceived;
      ++counters_.framesSuperseded;
      break;
    case v1::RECORD_KIND_COMMAND:
      (void)onCommand(e.payload(), {e.peer_key_id(), e.peer_address()}, now);
      break;
    case v1::RECORD_KIND_CLOCK_PROBE:
    case v1::RECORD_KIND_CLOCK_TIMEOUT: {
      const auto& p = e.probe();
      applyProbe(e.source() == "tracker" ? trackerClock_ : markerClock_,
                 {e.kind() == v1::RECORD_KIND_CLOCK_TIMEOUT, p.host_send_ns(), p.device_receive_ns(),
                  p.device_send_ns(), p.host_receive_ns(), p.device_session_id()});
      break;
    }
    case v1::RECORD_KIND_NAV_TIMER:
      publishNav(now, now);
      break;
    default:
      break;  // outputs, and kinds of a newer format: nothing to feed
  }
}

}  // namespace paonav::daemon
