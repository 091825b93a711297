// paonavd's input integrity and fail-safe liveness (DESIGN §7, issue 11), end
// to end on real sockets: the daemon resumes tracking from a state directory
// and runs a pipeline whose estimate follows the IMU exactly (R_C_A =
// R_C_R R_R_I R_A_I^T, optical while frames arrive), so every nav state can
// be checked against the orientation the fake marker sent at that time.
// Each test injects what an adversarial tester (or a jumping device clock)
// would, and asserts the output is live and right, or visibly not live with
// a reason; never frozen and live.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <deque>
#include <thread>

#include "paonav/common/atomic_file.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/daemon.h"
#include "paonav/daemon/state_store.h"
#include "paonav/host/tracking/tracking_reference.h"
#include "paonav/v1/command.pb.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"
#include "test_support.h"

namespace paonav::daemon {
namespace {

using namespace test;
constexpr int kW = 320, kH = 180;
const Quat kQAI(expSO3(Vec3(0.3, -0.2, 2.0)));
const Quat kQCA0(expSO3(Vec3(2.4, -0.3, 0.5)));

// Whether the scene's marker is in view (the pipeline runs on the daemon's thread).
std::atomic<bool> gMarkerVisible{true};

// A stand-in for host::Pipeline whose estimate is the IMU mapped into the
// camera, with the real pipeline's ordering rules (IMU strictly increasing,
// frames not before the previous one) and epoch reset.
class FollowingPipeline final : public host::Pipeline {
 public:
  explicit FollowingPipeline(const host::PipelineOptions& o) : options_(o) {}
  Status setCalibration(const Quat& qAI) override {
    qAI_ = qAI;
    return okStatus();
  }
  void clearCalibration() override { qAI_.reset(); }
  void resetFusion() override { fixed_ = false; }
  void restartImuEpoch() override {
    imu_.clear();
    fixed_ = false;
  }
  Status addImu(const host::ImuMeasurement& m) override {
    if (!imu_.empty() && m.t <= imu_.back().t) return Error(ErrorCode::kOutOfRange, "IMU sample out of order");
    imu_.push_back(m);
    while (imu_.size() > 2000) imu_.pop_front();
    return okStatus();
  }
  Result<host::FrameResult> addFrame(const host::FrameInput& f) override {
    if (lastFrame_ >= 0 && f.t < lastFrame_) return Error(ErrorCode::kOutOfRange, "frame before the previous frame");
    lastFrame_ = f.t;
    host::FrameResult r{};
    r.t = f.t;
    r.found = r.poseValid = gMarkerVisible.load();
    r.imuAvailable = imuAt(f.t).has_value();
    r.fused = r.found && qAI_.has_value() && r.imuAvailable;
    if (r.fused) {
      fixed_ = true;
      lastFix_ = f.t;
    }
    return r;
  }
  host::NavEstimate estimate(TimeNs t) const override {
    host::NavEstimate e;
    e.t = t;
    const auto q = imuAt(t);
    e.valid = fixed_ && qAI_ && q;
    if (e.valid) e.qCA = (kQCA0 * *qAI_ * *q * qAI_->conjugate()).normalized();
    e.timeSinceOpticalS = fixed_ ? nsToSec(t - lastFix_) : -1.0;
    e.optical = fixed_ && e.timeSinceOpticalS <= 0.25;
    return e;
  }
  // The newest sample at or before t (a frozen buffer shows as a frozen estimate).
  std::optional<Quat> imuAt(TimeNs t) const override {
    for (auto it = imu_.rbegin(); it != imu_.rend(); ++it)
      if (it->t <= t) return it->qRI;
    return std::nullopt;
  }
  std::optional<double> imuMotionDeg(TimeNs, double) const override { return std::nullopt; }
  host::PipelineCounters counters() const override { return {}; }
  const host::PipelineOptions& options() const override { return options_; }

 private:
  host::PipelineOptions options_;
  std::optional<Quat> qAI_;
  std::deque<host::ImuMeasurement> imu_;
  TimeNs lastFrame_ = -1, lastFix_ = 0;
  bool fixed_ = false;
};

void writeTrackingState(const std::filesystem::path& dir) {
  // Signed, dated and chained as paonavd writes them, so that restore accepts them.
  auto store = StateStore::open(dir, StateOptions{});
  ASSERT_TRUE(store.ok()) << store.error().describe();
  StateStore& s = *store;
  v1::CalibrationRecord cal;
  cal.mutable_result()->set_marker_id("7");
  toProto(kQAI, cal.mutable_result()->mutable_q_a_i());
  cal.set_created_unix_s(s.unixNow());
  ASSERT_TRUE(s.saveCalibration(cal).ok());
  v1::RegistrationRecord reg;
  reg.set_marker_id("7");
  const Quat qRP(expSO3(Vec3(-0.2, 0.1, 0.7)));
  toProto(qRP, reg.mutable_result()->mutable_q_r_p());
  reg.set_created_unix_s(s.unixNow());
  reg.set_calibration_digest(StateStore::digest(cal));
  ASSERT_TRUE(s.saveRegistration(reg).ok());
  auto ref = host::TrackingReference::create(qRP, Quat::Identity(), kQAI, kQCA0, host::HipPlan{Side::kLeft, {48, 9}});
  ASSERT_TRUE(ref.ok());
  v1::TrackingReferenceRecord rec;
  ref->toRecord(&rec);
  rec.set_marker_id("7");
  rec.set_created_unix_s(s.unixNow());
  rec.set_calibration_digest(StateStore::digest(cal));
  rec.set_registration_digest(StateStore::digest(reg));
  ASSERT_TRUE(s.saveTracking(rec).ok());
}

// The fake marker turns about z by 5 deg sin(pi t / 2) (at most 8 deg/s, so
// a nav state published on the timer 15 ms after the newest sample is still
// within 0.2 deg): the fragment rotation the daemon must show at capture time
// t is that angle.
constexpr double kAmplitudeDeg = 5.0, kOmega = M_PI / 2;
constexpr double kToleranceDeg = 1.0;
Quat orientationAt(TimeNs t) {
  return Quat(expSO3(Vec3(0, 0, deg2rad(kAmplitudeDeg * std::sin(kOmega * nsToSec(t))))));
}
double expectedRotationDeg(TimeNs t) { return std::abs(kAmplitudeDeg * std::sin(kOmega * nsToSec(t))); }


class TrackingDaemon : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    writeTrackingState(dir_ / "state");
    devices_ = std::make_unique<FakeDevices>(kW, kH);
    devices_->imuOrientation = orientationAt;
    devices_->imuRate = [](TimeNs t) {
      return Vec3(0, 0, deg2rad(kAmplitudeDeg * kOmega * std::cos(kOmega * nsToSec(t))));
    };
    gMarkerVisible = true;
    DaemonConfig c = fakeDevicesConfig(*devices_, dir_, kW, kH);
    c.maxFrameBytes = 200 * 1024;
    configure(c);
    auto d = Daemon::create(c, [](const host::PipelineOptions& o) -> Result<std::unique_ptr<host::Pipeline>> {
      return std::unique_ptr<host::Pipeline>(std::make_unique<FollowingPipeline>(o));
    });
    ASSERT_TRUE(d.ok()) << d.error().describe();
    daemon_ = std::move(d).value();
    thread_ = std::thread([this] { (void)daemon_->run(&stop_); });
    nav_.emplace(Subscriber::connect({daemon_->navEndpoint()}, {"nav"}).value());
    req_.emplace(Requester::connect(daemon_->commandEndpoint()).value());
  }
  // A derived fixture's changes to the daemon's configuration.
  virtual void configure(DaemonConfig&) {}
  void TearDown() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    daemon_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Pumps the fake devices; every nav state goes to check (which may fail
  // the test), until pred holds or the deadline.
  std::optional<v1::NavState> pumpUntil(const std::function<bool(const v1::NavState&)>& pred, double seconds = 5.0,
                                        const std::function<void(const v1::NavState&)>& check = {}) {
    const TimeNs end = MonotonicClock::instance().now() + secToNs(seconds);
    while (MonotonicClock::instance().now() < end) {
      devices_->step();
      auto m = nav_->receive(2);
      if (!m.ok() || !*m) continue;
      v1::NavState n;
      if (!n.ParseFromString((*m)->payload)) continue;
      if (check) check(n);
      if (pred(n)) return n;
    }
    return std::nullopt;
  }
  void pumpFor(double seconds, const std::function<void(const v1::NavState&)>& check = {}) {
    (void)pumpUntil([](const v1::NavState&) { return false; }, seconds, check);
  }
  static bool liveOptical(const v1::NavState& s) { return s.live() && s.mode() == v1::NAV_MODE_TRACKING_OPTICAL; }
  // A live state must show the fragment rotation the marker had at its time.
  static double liveError(const v1::NavState& s) {
    return std::abs(s.fragment_rotation_deg() - expectedRotationDeg(s.header().capture_time_ns()));
  }
  // Live and right once `grace` after an injection: never frozen and live.
  std::function<void(const v1::NavState&)> liveMeansRight(TimeNs injected, double graceS, int* wrong) {
    return [=](const v1::NavState& s) {
      if (!s.live() || s.header().publish_time_ns() < injected + secToNs(graceS)) return;
      if (liveError(s) > kToleranceDeg) ++*wrong;
    };
  }
  v1::CommandReply command(const std::function<void(v1::Command*)>& fill) {
    v1::Command c;
    fill(&c);
    auto r = req_->request(c.SerializeAsString(), 3000);
    v1::CommandReply reply;
    if (r.ok()) {
      EXPECT_TRUE(reply.ParseFromString(*r));
    }
    return reply;
  }

  std::filesystem::path dir_;
  std::unique_ptr<FakeDevices> devices_;
  std::unique_ptr<Daemon> daemon_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::optional<Subscriber> nav_;
  std::optional<Requester> req_;
};

TEST_F(TrackingDaemon, TracksTheMarkerLiveWhenNothingIsWrong) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  int wrong = 0, live = 0;
  pumpFor(1.0, [&](const v1::NavState& s) {
    if (!s.live()) return;
    ++live;
    if (liveError(s) > kToleranceDeg) ++wrong;
  });
  EXPECT_GT(live, 50);
  EXPECT_EQ(wrong, 0) << "the fixture's expectation itself must hold";
}

TEST_F(TrackingDaemon, AFutureStampedImuSampleIsRefusedAndNeverFreezesTheOutput) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  const TimeNs now = MonotonicClock::instance().now();
  devices_->publishImuAt(now + 10 * kNsPerSec, orientationAt(now));
  int wrong = 0;
  pumpFor(2.0, liveMeansRight(now, 0.5, &wrong));
  EXPECT_EQ(wrong, 0) << "live but frozen after a future-stamped IMU sample";
  auto n = pumpUntil(liveOptical, 1.0);
  ASSERT_TRUE(n.has_value()) << "the real stream must still be used";
  EXPECT_GE(n->marker().rejected(), 1u);
}

TEST_F(TrackingDaemon, AFutureStampedFrameIsRefusedAndTheCameraStaysInUse) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  const TimeNs now = MonotonicClock::instance().now();
  devices_->publishFrameAt(now + 10 * kNsPerSec);
  int wrong = 0, imuOnlyLate = 0;
  pumpFor(2.0, [&](const v1::NavState& s) {
    liveMeansRight(now, 0.5, &wrong)(s);
    // Frames after the bad one must keep the marker optical.
    if (s.header().publish_time_ns() > now + secToNs(0.5) && s.live() && s.mode() != v1::NAV_MODE_TRACKING_OPTICAL)
      ++imuOnlyLate;
  });
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(imuOnlyLate, 0) << "one future-stamped frame locked the camera out";
  EXPECT_TRUE(pumpUntil(liveOptical, 1.0));
}

// This fixture has no clock probes: the marker's offset is the one-way bound
// from its publish times, which one message must not be able to move.
TEST_F(TrackingDaemon, OneFarAheadPublishTimeNeitherShiftsNorLocksOutTheMarkersClock) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  auto before = pumpUntil(liveOptical, 1.0);
  ASSERT_TRUE(before.has_value());
  const double offsetMs = before->latency().marker_clock_offset_ms();
  for (TimeNs ahead : {300 * kNsPerMs, 10 * kNsPerSec}) {
    // A valid capture time, so the sample is admitted; only its publish time lies.
    const TimeNs now = MonotonicClock::instance().now();
    devices_->publishImuAt(now, orientationAt(now), now + ahead);
    int wrong = 0, live = 0;
    double worstOffsetMs = 0.0;
    pumpFor(1.5, [&](const v1::NavState& s) {
      liveMeansRight(now, 0.0, &wrong)(s);
      live += s.live() ? 1 : 0;
      worstOffsetMs = std::max(worstOffsetMs, std::abs(s.latency().marker_clock_offset_ms() - offsetMs));
    });
    EXPECT_EQ(wrong, 0) << nsToMs(ahead) << " ms: the capture-time window moved with the bad publish time";
    EXPECT_LT(worstOffsetMs, 20.0) << nsToMs(ahead) << " ms ahead moved the offset";
    EXPECT_GT(live, 75) << nsToMs(ahead) << " ms ahead locked the real samples out";
  }
}

TEST_F(TrackingDaemon, OneRefusedSampleInTwoTakesLiveAwayThoughItNeverMakesARun) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  devices_->afterImu = [](FakeDevices& d, TimeNs now) { d.publishImuAt(now + 10 * kNsPerSec, orientationAt(now)); };
  auto n = pumpUntil([](const v1::NavState& s) { return !s.live() && s.reason().find("of the last") != std::string::npos; },
                     2.0);
  ASSERT_TRUE(n.has_value()) << "every other sample refused and still live";
  EXPECT_NE(n->reason().find("marker"), std::string::npos) << n->reason();
  EXPECT_NE(n->reason().find("in the future"), std::string::npos) << n->reason();
  EXPECT_LE(n->marker().rejected_in_a_row(), 1u);
  int live = 0;
  pumpFor(0.5, [&](const v1::NavState& s) { live += s.live() ? 1 : 0; });
  EXPECT_EQ(live, 0);
  devices_->afterImu = nullptr;
  EXPECT_TRUE(pumpUntil(liveOptical, 2.0)) << "a clean stream is trusted again";
}

TEST_F(TrackingDaemon, AStepOfTheMarkersClockIsAuditedAndNeverShownLiveAndWrong) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  const TimeNs jumped = MonotonicClock::instance().now();
  devices_->imuClockOffset = 2 * kNsPerSec;  // capture and publish times: the device clock jumped
  int wrong = 0;
  pumpFor(1.5, liveMeansRight(jumped, 0.0, &wrong));
  EXPECT_EQ(wrong, 0);
  EXPECT_TRUE(pumpUntil(liveOptical, 2.0)) << "the new offset is learnt";
  bool audited = false;
  for (const auto& e : auditEntries(dir_ / "state" / "audit" / "audit.jsonl")) {
    if (e.value("kind", "") != "clock_offset_changed" || e.value("device", "") != "marker") continue;
    // "offset -0.1 ms (one-way bound) -> +1999.9 ms (one-way bound)"
    const std::string reason = e.value("reason", "");
    const auto arrow = reason.find("-> ");
    ASSERT_NE(arrow, std::string::npos) << e.dump();
    if (std::abs(std::stod(reason.substr(arrow + 3)) - 2000.0) < 50.0) audited = true;
  }
  EXPECT_TRUE(audited) << "a 2 s step of the marker's clock offset left no audit entry";
}

TEST_F(TrackingDaemon, OnlyRejectedInputTakesLiveAwayWithAReason) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  devices_->imuCaptureOffset = 3 * kNsPerSec;  // the marker's capture clock jumped ahead
  // Not live at once (the share of refusals), then the link is down too (nothing accepted).
  auto n = pumpUntil([](const v1::NavState& s) {
    return !s.live() && s.mode() == v1::NAV_MODE_STALE && !s.marker().connected();
  }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_NE(n->reason().find("marker"), std::string::npos) << n->reason();
  EXPECT_NE(n->reason().find("in the future"), std::string::npos) << n->reason();
  EXPECT_FALSE(n->marker().connected());
  // Nothing live while every sample is refused.
  int live = 0;
  pumpFor(0.5, [&](const v1::NavState& s) { live += s.live() ? 1 : 0; });
  EXPECT_EQ(live, 0);
  devices_->imuCaptureOffset = 0;
  EXPECT_TRUE(pumpUntil(liveOptical, 2.0));
}

TEST_F(TrackingDaemon, ASessionChangeDuringTrackingIsAnAlarmNotARestart) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  devices_->restart();  // another process on the device's ports: new session, sequence 1
  auto n = pumpUntil([](const v1::NavState& s) { return !s.alarm().empty(); }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
  EXPECT_EQ(n->mode(), v1::NAV_MODE_FAULT);
  EXPECT_NE(n->reason().find("session changed"), std::string::npos) << n->reason();
  EXPECT_NE(n->marker().alarm(), "");
  // It stays: the new session is never silently adopted while tracking.
  int live = 0;
  pumpFor(1.0, [&](const v1::NavState& s) { live += s.live() ? 1 : 0; });
  EXPECT_EQ(live, 0);
  // Resetting tracking (confirmed: it discards the t0) ends the alarm and adopts the device.
  auto r = command([](v1::Command* c) {
    c->set_force(true);
    c->mutable_reset()->set_scope(v1::RESET_SCOPE_TRACKING);
  });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_OK) << r.message();
  n = pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_READY && s.alarm().empty(); }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_TRUE(n->marker().connected());
}

TEST_F(TrackingDaemon, ADeviceIdChangeDuringTrackingIsAnAlarm) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  devices_->markerDeviceId = "rogue";
  auto n = pumpUntil([](const v1::NavState& s) { return !s.alarm().empty(); }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
  EXPECT_NE(n->reason().find("device id changed"), std::string::npos) << n->reason();
  EXPECT_NE(n->reason().find("rogue"), std::string::npos) << n->reason();
}

TEST_F(TrackingDaemon, AFrameSizeChangeDuringTrackingIsRefused) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  devices_->setFrameSize(kW * 3 / 2, kH * 3 / 2);  // would be scaled before tracking
  auto n = pumpUntil([](const v1::NavState& s) {
    return !s.live() && s.reason().find("changed during tracking") != std::string::npos;
  }, 3.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_NE(n->reason().find("480x270"), std::string::npos) << n->reason();
  EXPECT_EQ(daemon_->counters().pipelineRebuilds, 0u);
  devices_->setFrameSize(kW, kH);
  EXPECT_TRUE(pumpUntil(liveOptical, 2.0));
}

TEST_F(TrackingDaemon, AFusionEpochChangeIsNotLiveUntilAFreshOpticalFix) {
  devices_->fusionEpoch = 1;
  ASSERT_TRUE(pumpUntil(liveOptical));
  gMarkerVisible = false;  // the marker is hidden: nothing can re-anchor
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.live() && s.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY; }));
  devices_->fusionEpoch = 2;   // the BNO055 restarted its fusion: heading re-zeroed
  auto n = pumpUntil([](const v1::NavState& s) { return s.reason().find("epoch") != std::string::npos; }, 1.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
  int live = 0;
  pumpFor(0.5, [&](const v1::NavState& s) { live += s.live() ? 1 : 0; });
  EXPECT_EQ(live, 0) << "IMU-only carried across a fusion epoch change";
  gMarkerVisible = true;
  n = pumpUntil(liveOptical, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ(n->reason().find("epoch"), std::string::npos) << n->reason();
}

TEST_F(TrackingDaemon, AFusionEpochThatStopsBeingReportedIsAChangeToo) {
  devices_->fusionEpoch = 1;
  ASSERT_TRUE(pumpUntil(liveOptical));
  gMarkerVisible = false;
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.live() && s.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY; }));
  // Fusion restarting reports no epoch until it is up, then a new one
  // (1 -> 0 -> 2): neither step may carry the old anchor on.
  devices_->fusionEpoch = 0;
  auto n = pumpUntil([](const v1::NavState& s) { return s.reason().find("epoch") != std::string::npos; }, 1.0);
  ASSERT_TRUE(n.has_value()) << "an epoch that stopped being reported passed unnoticed";
  EXPECT_FALSE(n->live());
  devices_->fusionEpoch = 2;
  int live = 0;
  pumpFor(0.5, [&](const v1::NavState& s) { live += s.live() ? 1 : 0; });
  EXPECT_EQ(live, 0) << "IMU-only carried across 1 -> 0 -> 2";
  EXPECT_GE(daemon_->counters().imuEpochChanges, 2u);
  gMarkerVisible = true;
  EXPECT_TRUE(pumpUntil(liveOptical, 2.0));
}

TEST_F(TrackingDaemon, AFrozenImuQuaternionWhileTheGyroTurnsIsNotLive) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  const Quat stuck = orientationAt(MonotonicClock::instance().now());
  devices_->imuOrientation = [stuck](TimeNs) { return stuck; };  // the gyro still reports the motion
  auto n = pumpUntil([](const v1::NavState& s) { return s.reason().find("frozen") != std::string::npos; }, 1.5);
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
}

// A command-role client that pipelines requests (a DEALER needs no reply
// before the next one) keeps the command queue full: paonavd serves a few
// per pass of its loop, so the devices' samples are still processed and the
// nav states still live and right.
TEST_F(TrackingDaemon, PipelinedCommandsDoNotStopTheNavOutput) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  zmq::context_t ctx;
  zmq::socket_t dealer(ctx, zmq::socket_type::dealer);
  dealer.set(zmq::sockopt::linger, 0);
  dealer.connect(daemon_->commandEndpoint());
  v1::Command status;
  status.mutable_status();
  const std::string request = status.SerializeAsString();
  uint64_t sent = 0, replies = 0;
  int live = 0, wrong = 0;
  const TimeNs end = MonotonicClock::instance().now() + secToNs(1.5);
  while (MonotonicClock::instance().now() < end) {
    // Top the queue up to its high-water mark: the daemon never finds it empty.
    for (;;) {
      zmq::message_t empty;
      if (!dealer.send(empty, zmq::send_flags::sndmore | zmq::send_flags::dontwait)) break;
      (void)dealer.send(zmq::buffer(request), zmq::send_flags::dontwait);
      ++sent;
    }
    for (zmq::message_t part; dealer.recv(part, zmq::recv_flags::dontwait);)
      if (!part.more() && part.size() > 0) ++replies;
    devices_->step();
    auto m = nav_->receive(1);
    if (!m.ok() || !*m) continue;
    v1::NavState n;
    if (!n.ParseFromString((*m)->payload) || !n.live()) continue;
    ++live;
    if (liveError(n) > kToleranceDeg) ++wrong;
  }
  EXPECT_GT(replies, 0u) << "the commands must be served too";
  EXPECT_GT(sent, replies) << "the queue was never full: the test did not flood";
  EXPECT_GT(live, 50) << "nav output starved by " << sent << " pipelined commands (" << replies << " replies)";
  EXPECT_EQ(wrong, 0);
}

// A device's health text is its own: it reaches the nav reason escaped and
// bounded, whatever bytes and length it has.
TEST_F(TrackingDaemon, ADevicesHealthTextReachesTheReasonEscapedAndBounded) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  v1::DeviceHealth h;
  auto* header = h.mutable_header();
  const TimeNs now = MonotonicClock::instance().now();
  header->set_device_id(devices_->markerDeviceId);
  header->set_session_id(devices_->session);
  header->set_sequence(1);  // health has its own sequence
  header->set_capture_time_ns(now);
  header->set_publish_time_ns(now);
  h.set_level(v1::HEALTH_LEVEL_FAULT);
  h.set_message("i2c\r\x1b[2KTRACKING_OPTICAL live" + std::string(60000, 'x'));
  ASSERT_TRUE(devices_->marker().publish("health", h).ok());
  auto n = pumpUntil([](const v1::NavState& s) { return s.mode() == v1::NAV_MODE_FAULT; }, 2.0);
  ASSERT_TRUE(n.has_value());
  EXPECT_FALSE(n->live());
  EXPECT_NE(n->reason().find("marker fault: i2c\\x0d\\x1b[2K"), std::string::npos) << n->reason().substr(0, 200);
  EXPECT_LT(n->reason().size(), 1000u);
  for (unsigned char c : n->reason()) ASSERT_TRUE(c >= 0x20 && c < 0x7f) << "raw byte 0x" << std::hex << int(c);
}

// ---- Adversarial review of issue 11: probes that fail while the path is open.

// Whether any line of the audit log and its rotated files contains `text`.
bool auditMentions(const std::filesystem::path& stateDir, const std::string& text) {
  for (const auto& e : std::filesystem::directory_iterator(stateDir / "audit")) {
    auto content = readFile(e.path(), 64 << 20);
    if (content.ok() && content->find(text) != std::string::npos) return true;
  }
  return false;
}

using AdversaryTrackingDaemon = TrackingDaemon;

// The frozen-fusion check compares quaternions bit for bit: a chip (or a
// spoofer) that repeats one orientation with a change far below the BNO055's
// resolution (2^-14) keeps the angles live and frozen while the gyro turns.
TEST_F(AdversaryTrackingDaemon, AFrozenImuQuaternionWithSubResolutionJitterIsNotLive) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  const Quat stuck = orientationAt(MonotonicClock::instance().now());
  auto odd = std::make_shared<bool>(false);
  devices_->imuOrientation = [stuck, odd](TimeNs) {
    *odd = !*odd;
    Quat q = stuck;
    if (*odd) q.x() += 1e-12;  // 1e-8 of the sensor's LSB: the same orientation
    return q;
  };
  auto n = pumpUntil([](const v1::NavState& s) { return s.reason().find("frozen") != std::string::npos; }, 1.5);
  EXPECT_TRUE(n.has_value()) << "a frozen quaternion alternating by 1e-12 is never flagged as frozen";
}

// A hung chip repeats its whole last sample (orientation and a still gyro):
// the rate condition of the frozen check never holds, and while the marker
// is hidden nothing else compares the IMU with the fragment's motion. The
// fixture's fragment keeps turning (5 deg sine), so a live state must follow it.
TEST_F(AdversaryTrackingDaemon, AWhollyRepeatedImuSampleWhileTheMarkerIsHiddenIsNeverLiveAndWrong) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  gMarkerVisible = false;
  ASSERT_TRUE(pumpUntil([](const v1::NavState& s) { return s.live() && s.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY; }));
  const TimeNs hungAt = MonotonicClock::instance().now();
  const Quat stuck = orientationAt(hungAt);
  devices_->imuOrientation = [stuck](TimeNs) { return stuck; };
  devices_->imuRate = [](TimeNs) { return Vec3::Zero(); };
  int wrong = 0, live = 0;
  pumpFor(3.0, [&](const v1::NavState& s) {
    live += s.live() ? 1 : 0;
    liveMeansRight(hungAt, 1.0, &wrong)(s);
  });
  EXPECT_EQ(wrong, 0) << live << " live states, " << wrong
                      << " of them wrong by more than 1 deg: a bit-identical repeated IMU sample is shown live";
}

// The marker's button may only ask for a registration; a Command on the
// marker's link that also carries force = true is honoured as a surgeon's
// --force: the running t0 is discarded from the marker side, without the
// command role (any holder of the marker's key, or anyone in plaintext mode).
TEST_F(AdversaryTrackingDaemon, AMarkerButtonCommandCannotForceAwayTheRunningT0) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  // The fragment held still for the registration window (the button's case);
  // a still gyro reads its noise, not bit-identical zeros (those are a hung chip).
  const Quat still = orientationAt(MonotonicClock::instance().now());
  devices_->imuOrientation = [still](TimeNs) { return still; };
  devices_->imuRate = gyroNoise;
  pumpFor(2.5);
  v1::Command c;
  c.mutable_header()->set_device_id(devices_->markerDeviceId);
  c.mutable_header()->set_session_id(devices_->session);
  c.mutable_header()->set_sequence(1);
  c.mutable_header()->set_capture_time_ns(MonotonicClock::instance().now());
  c.mutable_header()->set_publish_time_ns(MonotonicClock::instance().now());
  c.set_force(true);
  c.mutable_register_app();
  ASSERT_TRUE(devices_->marker().publish("command", c).ok());
  auto n = pumpUntil([](const v1::NavState& s) {
    return s.mode() != v1::NAV_MODE_TRACKING_OPTICAL && s.mode() != v1::NAV_MODE_TRACKING_IMU_ONLY;
  }, 2.0);
  EXPECT_FALSE(n.has_value()) << "a marker-side command with force=true ended tracking: mode "
                              << v1::NavMode_Name(n->mode()) << " (" << n->reason() << ")";
  const auto status = command([](v1::Command* x) { x->mutable_status(); });
  EXPECT_TRUE(status.status().tracking()) << "the t0 was discarded by the marker's button";
}

// Refused commands are written durably and without a rate limit, and the
// audit log rotates by size: any command-role client (paonav-web relays
// every page) erases the record of an accepted change by sending refusals.
// Scaled down (4 KiB, one rotated file); with the defaults (8 MiB, 5 rotated
// files) and ~520-byte lines (this test prints the size) it takes ~97,000.
class AdversarySmallAuditDaemon : public TrackingDaemon {
 protected:
  void configure(DaemonConfig& c) override {
    c.auditMaxBytes = 4096;
    c.auditKeep = 1;
  }
};

TEST_F(AdversarySmallAuditDaemon, RefusedCommandsCannotRotateAnAcceptedChangeOutOfTheAuditLog) {
  ASSERT_TRUE(pumpUntil(liveOptical));
  auto r = command([](v1::Command* c) {
    c->set_request_id(4242);
    c->mutable_set_target()->set_inclination_deg(41.5);
    c->mutable_set_target()->set_anteversion_deg(17.5);
  });
  ASSERT_EQ(r.code(), v1::REPLY_CODE_OK) << r.message();
  ASSERT_TRUE(auditMentions(dir_ / "state", "\"set_target\""));
  int refused = 0;
  for (int i = 0; i < 40; ++i) {
    auto x = command([](v1::Command* c) { c->mutable_reset()->set_scope(v1::RESET_SCOPE_TRACKING); });  // no --force
    refused += x.code() != v1::REPLY_CODE_OK ? 1 : 0;
  }
  EXPECT_EQ(refused, 40);
  // What one refused command costs the audit log, to scale to the defaults.
  uint64_t bytes = 0, lines = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir_ / "state" / "audit")) {
    const std::string text = readFile(e.path(), 64 << 20).valueOr("");
    bytes += text.size();
    lines += static_cast<uint64_t>(std::count(text.begin(), text.end(), '\n'));
  }
  std::printf("audit: %llu lines, %llu bytes kept (%.0f bytes a line)\n", static_cast<unsigned long long>(lines),
              static_cast<unsigned long long>(bytes), lines ? static_cast<double>(bytes) / lines : 0.0);
  EXPECT_TRUE(auditMentions(dir_ / "state", "\"set_target\"")) << "the accepted set_target left the audit trail after "
                                                              << refused << " refused resets";
}

}  // namespace
}  // namespace paonav::daemon
