#pragma once
// The loopback hardware-in-the-loop rig (issue 7): the real paonav-tracker,
// paonav-marker and paonavd binaries, only the hardware simulated (rendered
// camera, register-level BNO055, simulated GPIO), talking over TCP on
// 127.0.0.1 exactly as over WiFi. One scenario and one sim epoch for all
// three; every port chosen free at start and kept across restarts, so a
// killed program can be brought back on the same endpoints.
// Every link is CURVE-encrypted with keys generated at start (the secure path
// is the tested path): paonavd pins both devices' keys, the devices admit only
// paonavd's key, and the test talks to paonavd as "hil-command" (role command);
// "hil-watch" (role watch) is on the allow-list too, and "web" (role command
// on paonavd, host on the tracker) for paonav-web.
// The programs are the ones built in this build tree (testing::builtProgram).

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "paonav/common/scenario.h"
#include "paonav/common/transport.h"
#include "paonav/testing/child_process.h"
#include "paonav/v1/command.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"

namespace paonav::hil {

struct HilOptions {
  std::string name = "hil";            // work directory name under /tmp
  std::string scenarioToml;            // scenario file contents ("" = built-in)
  std::string fusion = "mekf";
  std::string size = "960x540";        // camera frames: smaller than 720p to spare the 2 cores
  int fps = 30;
  double epochLeadS = 2.5;             // scenario time zero this long after start
  double staleTimeoutMs = 150.0;
  bool curve = true;                   // false: every program with --plaintext
  std::vector<std::string> trackerArgs;  // more paonav-tracker options (e.g. --jpeg-threads 1)
};

struct NavSample {
  TimeNs received = 0;                 // CLOCK_MONOTONIC when the test received it
  v1::NavState nav;
};

class LoopbackSystem {
 public:
  static Result<std::unique_ptr<LoopbackSystem>> start(const HilOptions& options);
  // start() and then the workflow up to tracking (runWorkflowToTracking); a
  // refused step fails with the daemon's reason and the program logs.
  static Result<std::unique_ptr<LoopbackSystem>> startTracking(const std::string& name,
                                                               const std::string& scenarioToml);
  ~LoopbackSystem();

  const Scenario& scenario() const { return scenario_; }
  TimeNs epoch() const { return epoch_; }
  // Scenario time now, ns (monotonic now - epoch).
  TimeNs scenarioNow() const;
  // Sleeps until scenario time t (seconds); returns at once if past.
  void sleepUntilScenario(double seconds) const;
  double phaseStartS(const std::string& name) const;
  double phaseEndS(const std::string& name) const;

  // One command to paonavd; kTimeout when it does not answer.
  Result<v1::CommandReply> command(const v1::Command& command, int timeoutMs = 3000);
  Result<v1::CommandReply> calibrate(v1::CalibrationAction action);
  Result<v1::CommandReply> registerApp();
  Result<v1::CommandReply> track();
  // The workflow up to tracking, at the scenario's phase times; fails the
  // first step that is refused, with the daemon's reason.
  struct WorkflowReplies {
    v1::CommandReply calibration, registration, tracking;
  };
  Result<WorkflowReplies> runWorkflowToTracking();
  // The replies of the workflow run by startTracking().
  const WorkflowReplies& workflow() const { return workflow_; }

  // Nav states received so far (all of them since start or the last clear).
  std::vector<NavSample> nav() const;
  std::vector<NavSample> navBetween(TimeNs fromMonotonic, TimeNs toMonotonic) const;
  void clearNav();
  // paonavd's newest health report (its counters), if one arrived.
  std::optional<v1::DeviceHealth> daemonHealth() const;

  // paonav-web, the theatre display, on a free HTTP port: nav and commands
  // from paonavd, camera frames from the tracker, with the "web" key.
  // Stopped with the system. Fails if it does not print its page address.
  Status startWeb();
  std::string webUrl() const;   // "http://127.0.0.1:PORT" once started
  int webPort() const { return webPort_; }
  testing::ChildProcess* web() { return web_ ? &*web_ : nullptr; }

  // The programs. kill -9 with kill(); start again with restart*().
  testing::ChildProcess& tracker() { return *tracker_; }
  testing::ChildProcess& marker() { return *marker_; }
  testing::ChildProcess& daemon() { return *daemon_; }
  Status restartTracker();
  Status restartMarker();
  Status restartDaemon();
  // The endpoints the devices publish on (to inject traffic after killing one).
  std::string trackerPublishEndpoint() const;
  std::string markerPublishEndpoint() const;
  // paonavd's own endpoints.
  std::string navEndpoint() const;
  std::string commandEndpoint() const;
  // All three program logs, for a failure message.
  std::string logs() const;
  const std::string& workDir() const { return dir_; }
  // The generated keys: KEYS/ID.key and ID.pub for paonavd, tracker, marker,
  // hil-command and hil-watch; clients.toml and devices.toml allow-lists.
  std::string keyDir() const { return dir_ + "/keys"; }
  bool curve() const { return options_.curve; }
  // Client socket options talking to paonavd as key `id` (pinned to paonavd.pub).
  Result<SocketOptions> clientOptions(const std::string& id) const;
  // Makes `s` a CURVE server holding the tracker's (or marker's) own key and
  // admitting paonavd: an impostor that stole the device's key.
  Status secureAsDevice(zmq::socket_t& s, bool tracker) const;

 private:
  LoopbackSystem() = default;
  Status startTracker();
  Status startMarker();
  Status startDaemon();
  Status makeKeys();
  std::vector<std::string> securityArgs(const std::string& program) const;
  void navLoop();

  HilOptions options_;
  Scenario scenario_ = Scenario::builtIn();
  std::string dir_;
  std::string scenarioArg_;            // "sim" or "sim:FILE"
  TimeNs epoch_ = 0;
  int trackerPort_ = 0, trackerControlPort_ = 0, markerPort_ = 0, markerControlPort_ = 0;
  int navPort_ = 0, commandPort_ = 0;
  int webPort_ = 0;
  std::optional<testing::ChildProcess> tracker_, marker_, daemon_, web_;
  std::optional<Requester> requester_;
  uint64_t requestId_ = 1;
  WorkflowReplies workflow_;

  std::atomic<bool> stop_{false};
  std::thread navThread_;
  mutable std::mutex navMutex_;
  std::vector<NavSample> nav_;
  std::optional<v1::DeviceHealth> health_;
};

// The loopback scenarios: the whole workflow shortened in time (not in its
// checks). `motionExtra` adds lines to [motion]; `tables` adds whole tables
// ([imu], [camera], [[occlusion]], [[fault]]) after it.
struct ShortWorkflow {
  std::string name;
  int seed = 1;
  int calibrationPoses = 8;
  int reorientations = 8;
  double reorientHoldS = 2.0;
  std::string motionExtra;
  std::string tables;
};
std::string scenarioToml(const ShortWorkflow& w);

// Angle error helpers against the scenario's ground truth at the nav state's
// capture time (host clock = device clock on one machine).
AcetabularOrientation truthAt(const LoopbackSystem& sys, const v1::NavState& nav);

}  // namespace paonav::hil
