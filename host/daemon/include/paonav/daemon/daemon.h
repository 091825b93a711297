#pragma once
// paonavd's runtime: the sockets, the processing loop and the wiring between
// the devices, the Workflow (state machine + host core) and the clients.
//
// One thread runs the loop (the workflow and the pipeline are single-
// threaded); two ClockProber threads measure the device clock offsets. Per
// iteration: drain the marker (IMU, health, button commands) and publish one
// NavState per IMU sample at that sample's time; drain the tracker to its
// newest frame (older ones are dropped and counted, never queued), drop it
// too if older than input.max_frame_age_ms, decode (TurboJPEG) and process
// it; answer commands; when the IMU is silent publish on a timer so STALE is
// visible; health once a second; systemd watchdog.
//
// The sockets only deliver: every message, command, probe result and timer
// firing goes through one handler (onMarkerMessage, processFrame,
// onCommand, applyProbes, publishNav) with the host time the loop took, and
// is recorded with that time (daemon_recording.cpp). A replay daemon
// (createReplay) has no sockets: feed() hands the recorded events to the
// same handlers, so the recorded nav states come out again.

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "paonav/common/clock.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/recording_writer.h"
#include "paonav/common/result.h"
#include "paonav/common/socket_monitor.h"
#include "paonav/common/transport.h"
#include "paonav/daemon/audit_log.h"
#include "paonav/daemon/clock_sync.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/device_link.h"
#include "paonav/daemon/igtl_server.h"
#include "paonav/daemon/imu_freeze_check.h"
#include "paonav/daemon/jpeg_decoder.h"
#include "paonav/common/systemd_notify.h"
#include "paonav/daemon/workflow.h"
#include "paonav/host/pipeline.h"
#include "paonav/v1/nav.pb.h"
#include "paonav/v1/recording.pb.h"

namespace paonav::daemon {

// Named text fields of a security or audit event, in order: {"device", "marker"}, ...
using AuditFields = std::vector<std::pair<std::string, std::string>>;

// Who sent a command, as far as the transport could tell.
struct CommandOrigin {
  std::string keyId;        // authenticated CURVE key id (empty: plaintext link)
  std::string peerAddress;  // the peer's network address as ZeroMQ reports it
};

// "calibrate CALIBRATION_ACTION_START", "set_target", ...: for the log and the audit entries.
std::string commandName(const v1::Command& c);

using PipelineFactory = std::function<Result<std::unique_ptr<host::Pipeline>>(const host::PipelineOptions&)>;

struct DaemonCounters {
  uint64_t framesReceived = 0;
  uint64_t framesSuperseded = 0;  // a newer frame was already waiting
  uint64_t framesStale = 0;       // older than max_frame_age_ms when taken
  uint64_t framesRejected = 0;    // malformed, oversized, undecodable, wrong size
  uint64_t framesProcessed = 0;
  uint64_t imuReceived = 0, imuRejected = 0;
  uint64_t imuTimeNudged = 0;     // in-sequence sample moved forward by <5 ms after a clock re-estimate
  uint64_t commands = 0, commandsMalformed = 0, buttonCommands = 0;
  uint64_t navPublished = 0, healthPublished = 0;
  uint64_t pipelineRebuilds = 0;
  uint64_t framesSizeRefused = 0;   // another frame size while tracking: refused, never rebuilt
  uint64_t imuEpochChanges = 0;     // BNO055 fusion restarts seen (ImuSample.fusion_epoch)
  uint64_t securityEvents = 0, securityEventsSuppressed = 0;
  // Failed handshakes seen by the socket monitors: on a device's sockets, on paonavd's servers.
  uint64_t trackerHandshakeFailures = 0, markerHandshakeFailures = 0, clientHandshakeFailures = 0;
};

// What a replay daemon reports: each nav state it would have published, and
// each command reply.
struct ReplayObserver {
  std::function<void(const v1::NavState&)> nav;
  std::function<void(const v1::CommandReply&)> reply;
};

class Daemon {
 public:
  // Loads the intrinsics, creates the pipeline (factory: host::Pipeline::create
  // unless given), restores the state directory, binds and connects the sockets.
  static Result<std::unique_ptr<Daemon>> create(DaemonConfig config, PipelineFactory factory = {},
                                                const Clock& clock = MonotonicClock::instance());
  ~Daemon();

  // Runs until *stop becomes true (or stopRequested()). Tells systemd READY=1 first.
  Status run(const std::atomic<bool>* stop = nullptr);

  const std::string& navEndpoint() const { return nav_->endpoint(); }
  const std::string& commandEndpoint() const { return commands_->endpoint(); }
  // The OpenIGTLink server's port (0: [igtl] not enabled).
  int igtlPort() const { return igtl_ ? igtl_->port() : 0; }
  const DaemonCounters& counters() const { return counters_; }
  const std::vector<std::string>& restoreNotes() const { return restoreNotes_; }
  const AuditLog& auditLog() const { return *audit_; }
  // The session recording ([recording]); null when disabled.
  const RecordingWriter* recorder() const { return recorder_.get(); }

  // A daemon without sockets for paonav-replay: the configuration is the
  // caller's (normally readDaemonConfig of header.config_toml, options on
  // top), the state restored at start is the header's, written with a fresh
  // key into config.stateDir (an empty scratch directory), and the intrinsics
  // are config.intrinsicsFile. Time is `clock`: the caller sets it to each
  // record's receive time before feed().
  static Result<std::unique_ptr<Daemon>> createReplay(DaemonConfig config, const v1::RecordingHeader& header,
                                                      const Clock& clock, ReplayObserver observer);
  // One recorded event (inputs, commands, probes, timer firings) through the
  // handlers the live loop uses; recorded outputs are ignored.
  void feed(const v1::RecordEnvelope& e);

 private:
  Daemon(DaemonConfig config, PipelineFactory factory, const Clock& clock);
  Status init();
  // Pipeline, audit log, state store and workflow (restored): everything but sockets.
  Status initCore();
  void drainMarker(TimeNs now);
  void drainTracker(TimeNs now);
  // The handlers of one message each, shared by the loop and feed().
  void onMarkerMessage(const Message& msg, TimeNs now);
  void onTrackerMessage(const Message& msg, TimeNs now);
  void onUnreadable(DeviceLink& link, const std::string& error, TimeNs now);
  v1::CommandReply onCommand(const std::string& request, const CommandOrigin& origin, TimeNs now);
  // Takes the probers' results into the clock estimates (recorded).
  void applyProbes(TimeNs now);
  // Recording (daemon_recording.cpp): the header once the state is restored,
  // then one envelope per event; nothing when disabled or replaying.
  void startRecording();
  void record(v1::RecordKind kind, std::string_view source, std::string_view topic, std::string_view payload,
              TimeNs now);
  // Health's part of the recording: a warning (and one audit entry per
  // problem) while records are lost.
  void checkRecording();
  // Re-connects a device that stayed silent (see Subscriber::reconnect).
  void healLinks(TimeNs now);
  void processFrame(const Message& m, TimeNs now);
  void serveCommands();
  void onImuMessage(const std::string& payload, TimeNs now);
  void publishNav(TimeNs t, TimeNs now);
  void publishHealth(TimeNs now);
  InputCondition inputCondition(TimeNs now) const;
  Status rebuildPipeline(int width, int height);
  // One place for every security event (refused key, malformed or oversized
  // message, id or session change, timestamp rejection, ...): logged at warn
  // and written to the audit log (DESIGN §7). `kind` is a short snake_case name.
  void securityEvent(std::string_view kind, const AuditFields& fields);
  // One audit entry per state-changing command (not polling): who sent it,
  // the request id, the reply, and the workflow state values it changed.
  void auditCommand(const v1::Command& c, const CommandOrigin& origin, std::string_view source,
                    const v1::CommandReply& reply, const nlohmann::json& before, const nlohmann::json& after);
  // securityEvent for input integrity, at most one per kind and second (the
  // rest are counted and reported with the next one).
  void inputSecurityEvent(const std::string& kind, const DeviceLink& link, const std::string& reason, TimeNs now);
  // Device ids and sessions are pinned while tracking (DESIGN §7); ending
  // tracking (reset) clears an identity alarm and adopts the device.
  void updatePins(TimeNs now);
  // The data sample's verdict: true when it may be used.
  bool admitted(DeviceLink& link, ClockSync& clock, const Admission& a, TimeNs now);
  // Loads [security]: the key pair, the allow-list and the pinned device keys.
  Status loadSecurity();
  // ZAP refusals (taken from the handler's thread) into securityEvent.
  void drainSecurityEvents();
  // Socket monitors (daemon_links.cpp): a failed handshake on a device's
  // socket becomes that link's transport problem (named in the reason while
  // the link is down) and a `handshake_failed` security event; on paonavd's
  // own servers, a security event. The loss of an established device
  // connection is a `peer_disconnected` event.
  struct SocketSource {
    DeviceLink* link;   // null: one of paonavd's servers
    LinkSocket socket;
    std::string label;  // "marker", "tracker control", "nav", ...
    bool client;        // paonavd connects out with a pinned server key
  };
  Status attachMonitors();
  void drainSocketEvents(TimeNs now);
  void onSocketEvent(const SocketSource& source, const SocketEvent& e, TimeNs now);
  // A step of a device clock offset (ClockSync::takeChange) is a
  // `clock_offset_changed` security event; learning it is logged.
  void reportClockChanges(TimeNs now);

  DaemonConfig config_;
  LinkSecurity security_;
  std::string trackerKey_, markerKey_;  // pinned device public keys (Z85), CURVE only
  PipelineFactory factory_;
  const Clock& clock_;
  CameraIntrinsics calibrated_;
  host::PipelineOptions pipelineOptions_;
  std::unique_ptr<host::Pipeline> pipeline_;
  std::unique_ptr<Workflow> workflow_;
  std::optional<Publisher> nav_;
  std::optional<Replier> commands_;
  std::optional<Subscriber> trackerSub_, markerSub_;
  TimeNs trackerReconnect_ = 0, markerReconnect_ = 0;  // last heal attempt, host ns
  // After the sockets they watch: destroyed first.
  std::optional<SocketMonitor> trackerSubMonitor_, markerSubMonitor_, navMonitor_, commandMonitor_;
  std::map<std::string, bool> socketUp_;  // per SocketSource label: a handshake succeeded, no disconnect since
  DeviceLink trackerLink_{"tracker"}, markerLink_{"marker"};
  ClockSync trackerClock_, markerClock_;
  ProbeInbox trackerProbes_, markerProbes_;
  std::unique_ptr<ClockProber> trackerProber_, markerProber_;
  // CURVE on each link (the nav state reports it): from the sockets, or the recording.
  struct Encryption {
    bool tracker = false, marker = false, nav = false, command = false;
  } encrypted_;
  std::unique_ptr<RecordingWriter> recorder_;
  std::string recordingProblem_;   // the last one reported (health, audit)
  std::optional<ReplayObserver> replay_;  // set: a replay daemon, no sockets
  std::function<int64_t()> unixNow_;      // the state store's clock (replay: the recording's)
  JpegDecoder jpeg_;
  GrayImage image_;
  SystemdNotifier systemd_;
  DaemonCounters counters_;
  std::vector<std::string> restoreNotes_;
  std::unique_ptr<AuditLog> audit_;
  std::string auditProblem_;  // the last audit write failure, for health (a warning, never a stop)
  uint64_t sessionId_ = 0;
  HeaderStamper navStamper_, healthStamper_;
  TimeNs started_ = 0, lastNavPublish_ = -1, lastHealth_ = -1;
  TimeNs lastFrameHost_ = -1, lastImuHost_ = -1;
  TimeNs lastImuReceived_ = -1;  // host receive time of the last accepted IMU sample
  std::string lastDetectionMode_;
  std::optional<double> lastMarkerRow_;  // image row of the marker's centre in the last frame
  v1::NavDetection lastDetection_;  // of the newest processed frame, sent with every nav state
  double lastFrameProcessingMs_ = 0.0;
  double navRateHz_ = 0.0;  // nav states per second over the last health period
  uint32_t lastImuSysError_ = 0;
  std::string lastRefusedSize_;
  std::unique_ptr<IgtlServer> igtl_;  // [igtl] enabled: OpenIGTLink to 3D Slicer
  EventLimiter securityLimiter_;
  ImuFreezeCheck imuFreeze_;  // over the accepted IMU samples
  uint32_t imuEpoch_ = 0;      // last ImuSample.fusion_epoch reported (0: none yet)
  uint32_t imuEpochLast_ = 0;  // the last sample's, 0 included
};

}  // namespace paonav::daemon
