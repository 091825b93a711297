// The daemon's building blocks: device links, clock sync, state files,
// config, intrinsics files, JPEG decoding.
#include <gtest/gtest.h>

#include <limits>
#include <turbojpeg.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/core.hpp>

#include "paonav/common/atomic_file.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/clock_sync.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/device_link.h"
#include "paonav/daemon/frame_timing.h"
#include "paonav/daemon/intrinsics_file.h"
#include "paonav/daemon/jpeg_decoder.h"
#include "paonav/daemon/state_store.h"

namespace paonav::daemon {
namespace {

std::filesystem::path freshDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("paonav-parts-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

v1::Header header(uint64_t session, uint64_t seq) {
  v1::Header h;
  h.set_device_id("marker-07");
  h.set_session_id(session);
  h.set_sequence(seq);
  return h;
}

TEST(DeviceLink, CountsGapsAsDroppedAndRefusesRewinds) {
  DeviceLink l("marker");
  EXPECT_EQ(l.observe("imu", header(1, 10), 100, true), LinkVerdict::kAccepted);
  EXPECT_EQ(l.observe("imu", header(1, 13), 200, true), LinkVerdict::kAccepted);
  EXPECT_EQ(l.dropped(), 2u);
  EXPECT_EQ(l.observe("imu", header(1, 13), 300, true), LinkVerdict::kRejected);
  EXPECT_EQ(l.observe("imu", header(1, 5), 300, true), LinkVerdict::kRejected);
  EXPECT_EQ(l.rejected(), 2u);
  // Another topic has its own sequence.
  EXPECT_EQ(l.observe("health", header(1, 1), 300, false), LinkVerdict::kAccepted);
  EXPECT_EQ(l.messages(), 3u);
}

TEST(DeviceLink, ANewSessionIsARestartNotARewind) {
  DeviceLink l("marker");
  ASSERT_EQ(l.observe("imu", header(1, 500), 100, true), LinkVerdict::kAccepted);
  EXPECT_EQ(l.observe("imu", header(2, 0), 200, true), LinkVerdict::kRestarted);
  EXPECT_EQ(l.restarts(), 1u);
  EXPECT_EQ(l.rejected(), 0u);
  EXPECT_EQ(l.sessionId(), 2u);
  EXPECT_EQ(l.observe("imu", header(2, 1), 300, true), LinkVerdict::kAccepted);
}

TEST(DeviceLink, GoesStaleWithoutDataEvenWhenHealthArrives) {
  DeviceLink l("tracker");
  EXPECT_TRUE(l.stale(0, msToNs(150)));
  ASSERT_EQ(l.observe("frame", header(1, 1), msToNs(1000), true), LinkVerdict::kAccepted);
  EXPECT_FALSE(l.stale(msToNs(1100), msToNs(150)));
  ASSERT_EQ(l.observe("health", header(1, 1), msToNs(1200), false), LinkVerdict::kAccepted);
  EXPECT_TRUE(l.stale(msToNs(1200), msToNs(150)));
  v1::LinkStatus s;
  l.fill(&s, msToNs(1200), msToNs(150));
  EXPECT_FALSE(s.connected());
  EXPECT_DOUBLE_EQ(s.last_message_age_ms(), 200.0);
}

TEST(DeviceLink, MalformedMessagesAreCountedAndDoNotRefreshLiveness) {
  DeviceLink l("marker");
  l.reject();
  l.reject();
  EXPECT_EQ(l.rejected(), 2u);
  EXPECT_FALSE(l.everHeard());
}

// The input guard (DESIGN §7): one place per link.
v1::Header stamped(uint64_t session, uint64_t seq, const std::string& id = "marker-07") {
  v1::Header h = header(session, seq);
  h.set_device_id(id);
  return h;
}

TEST(DeviceLinkGuard, OneFutureSampleIsRefusedAndNeverBecomesTheReference) {
  DeviceLink l("marker");
  const TimeNs t = 10 * kNsPerSec;
  ASSERT_TRUE(l.admit("imu", stamped(1, 1), t, t).accepted());
  l.accepted(t);
  const Admission future = l.admit("imu", stamped(1, 2), t + 10 * kNsPerSec, t + kNsPerMs);
  EXPECT_EQ(future.verdict, LinkVerdict::kRejected);
  EXPECT_EQ(future.eventKind, "timestamp_rejected");
  EXPECT_NE(future.reason.find("10 s in the future"), std::string::npos) << future.reason;
  // The next real sample (its sequence follows the refused one) is used.
  const Admission next = l.admit("imu", stamped(1, 3), t + 2 * kNsPerMs, t + 2 * kNsPerMs);
  EXPECT_TRUE(next.accepted()) << next.reason;
  l.accepted(t + 2 * kNsPerMs);
  EXPECT_EQ(l.rejectedRun(), 0);
  EXPECT_EQ(l.timeRejected(), 1u);
  EXPECT_EQ(l.dropped(), 1u);
}

TEST(DeviceLinkGuard, TheWindowHasTwoSides) {
  LinkPolicy p;
  p.maxFutureNs = 100 * kNsPerMs;
  p.maxAgeNs = 500 * kNsPerMs;
  DeviceLink l("tracker", p);
  const TimeNs now = 20 * kNsPerSec;
  EXPECT_TRUE(l.admit("frame", stamped(1, 1), now + 90 * kNsPerMs, now).accepted());
  EXPECT_FALSE(l.admit("frame", stamped(1, 2), now + 110 * kNsPerMs, now).accepted());
  EXPECT_TRUE(l.admit("frame", stamped(1, 3), now - 490 * kNsPerMs, now).accepted());
  const Admission old = l.admit("frame", stamped(1, 4), now - 3200 * kNsPerMs, now);
  EXPECT_FALSE(old.accepted());
  EXPECT_NE(old.reason.find("3.2 s in the past"), std::string::npos) << old.reason;
}

TEST(DeviceLinkGuard, ACaptureTimeAtTheInt64LimitsDoesNotWrapIntoTheWindow) {
  DeviceLink l("marker");
  const TimeNs now = 20 * kNsPerSec;
  // now + INT64_MIN: capture - now and now - capture both wrap to INT64_MIN,
  // which is "not too far ahead" and "not too old" at once.
  const TimeNs wrapped = static_cast<TimeNs>(static_cast<uint64_t>(now) + (uint64_t{1} << 63));
  for (TimeNs t : {wrapped, std::numeric_limits<TimeNs>::max(), std::numeric_limits<TimeNs>::min()})
    EXPECT_FALSE(l.admit("imu", stamped(1, 1), t, now).accepted()) << t;
  EXPECT_TRUE(l.admit("imu", stamped(1, 1), now, now).accepted());
}

TEST(DeviceLinkGuard, OnlyAcceptedSamplesKeepTheLinkUpAndARunOfRejectionsIsNamed) {
  LinkPolicy p;
  p.rejectRun = 5;
  DeviceLink l("marker", p);
  const TimeNs t = kNsPerSec;
  ASSERT_TRUE(l.admit("imu", stamped(1, 1), t, t).accepted());
  l.accepted(t);
  for (uint64_t i = 0; i < 5; ++i) {
    const TimeNs now = t + static_cast<TimeNs>(i + 1) * 10 * kNsPerMs;
    EXPECT_FALSE(l.admit("imu", stamped(1, 2 + i), now + 3 * kNsPerSec, now).accepted());
  }
  EXPECT_TRUE(l.stale(t + 200 * kNsPerMs, 150 * kNsPerMs)) << "messages arrived, none accepted";
  EXPECT_TRUE(l.rejectedTooOften());
  EXPECT_EQ(l.rejectionText(), "marker: 5 samples in a row rejected: capture time 3 s in the future");
  // A sample the pipeline refused counts too; an accepted one ends the run.
  ASSERT_TRUE(l.admit("imu", stamped(1, 8), t + 100 * kNsPerMs, t + 100 * kNsPerMs).accepted());
  l.reject("refused by the pipeline: out of order");
  EXPECT_EQ(l.rejectedRun(), 6);
  ASSERT_TRUE(l.admit("imu", stamped(1, 9), t + 110 * kNsPerMs, t + 110 * kNsPerMs).accepted());
  l.accepted(t + 110 * kNsPerMs);
  EXPECT_FALSE(l.rejectedTooOften());
  EXPECT_FALSE(l.stale(t + 120 * kNsPerMs, 150 * kNsPerMs));
}

TEST(DeviceLinkGuard, OneBadSampleInTwoTakesLiveAwayByItsShareThoughItNeverMakesARun) {
  DeviceLink l("marker");  // defaults: 20 % of the last 50
  TimeNs t = kNsPerSec;
  uint64_t seq = 1;
  int flaggedAfter = -1;
  for (int i = 0; i < 40; ++i, t += 10 * kNsPerMs) {
    if (i % 2 == 0) {
      ASSERT_TRUE(l.admit("imu", stamped(1, seq++), t, t).accepted());
      l.accepted(t);
    } else {
      EXPECT_FALSE(l.admit("imu", stamped(1, seq++), t + 3 * kNsPerSec, t).accepted());
    }
    EXPECT_LE(l.rejectedRun(), 1);
    if (flaggedAfter < 0 && l.rejectedTooOften()) flaggedAfter = i + 1;
  }
  EXPECT_EQ(flaggedAfter, 20) << "the 10th refusal of 20 samples reaches 20 % of 50";
  EXPECT_FALSE(l.rejectedInARow());
  EXPECT_FALSE(l.stale(t, 150 * kNsPerMs)) << "samples are still accepted: the link is up, but not trusted";
  EXPECT_EQ(l.rejectionText(), "marker: 20 of the last 40 samples rejected (limit 10): capture time 3 s in the future");
  {
    DeviceLink restarted = l;  // a new session (not pinned) starts with a clean window
    ASSERT_EQ(restarted.admit("imu", stamped(2, 1), t, t).verdict, LinkVerdict::kRestarted);
    restarted.accepted(t);
    EXPECT_FALSE(restarted.rejectedTooOften());
  }
  // Clean samples push the refusals out of the window.
  int clearedAfter = -1;
  for (int i = 0; i < 50; ++i, t += 10 * kNsPerMs) {
    ASSERT_TRUE(l.admit("imu", stamped(1, seq++), t, t).accepted());
    l.accepted(t);
    if (clearedAfter < 0 && !l.rejectedTooOften()) clearedAfter = i + 1;
  }
  EXPECT_EQ(clearedAfter, 32) << "9 refusals left of the last 50";
}

TEST(DeviceLinkGuard, AFailedHandshakeIsNamedUntilASampleOrAHandshakeSucceeds) {
  DeviceLink l("marker");
  l.setTransportProblem(LinkSocket::kData, "marker handshake failed: server key does not match the pinned key");
  l.setTransportProblem(LinkSocket::kControl, "marker control handshake failed");
  EXPECT_EQ(l.transportProblem(LinkSocket::kData), "marker handshake failed: server key does not match the pinned key");
  const TimeNs t = kNsPerSec;
  ASSERT_TRUE(l.admit("imu", stamped(1, 1), t, t).accepted());
  l.accepted(t);
  EXPECT_TRUE(l.transportProblem(LinkSocket::kData).empty()) << "a sample only comes through a good handshake";
  EXPECT_FALSE(l.transportProblem(LinkSocket::kControl).empty()) << "the control socket is another connection";
  l.clearTransportProblem(LinkSocket::kControl);
  EXPECT_TRUE(l.transportProblem(LinkSocket::kControl).empty());
}

TEST(DeviceLinkGuard, AWildSequenceJumpIsRefusedOnceAndADeviceThatSkippedResynchronises) {
  LinkPolicy p;
  p.maxSequenceJump = 100;
  DeviceLink l("marker", p);
  const TimeNs t = kNsPerSec;
  ASSERT_TRUE(l.admit("imu", stamped(1, 10), t, t).accepted());
  const Admission jump = l.admit("imu", stamped(1, 5000), t, t);
  EXPECT_EQ(jump.verdict, LinkVerdict::kRejected);
  EXPECT_EQ(jump.eventKind, "sequence_jump");
  EXPECT_TRUE(l.admit("imu", stamped(1, 11), t, t).accepted()) << "the real stream goes on";
  // A device that really skipped: the sample after the jump continues it.
  EXPECT_FALSE(l.admit("imu", stamped(1, 9000), t, t).accepted());
  EXPECT_TRUE(l.admit("imu", stamped(1, 9001), t, t).accepted());
  EXPECT_TRUE(l.admit("imu", stamped(1, 9002), t, t).accepted());
  EXPECT_EQ(l.sequenceJumps(), 2u);
}

TEST(DeviceLinkGuard, WhilePinnedANewSessionOrDeviceIdIsAnAlarmUntilUnpinned) {
  DeviceLink l("marker");
  const TimeNs t = kNsPerSec;
  ASSERT_TRUE(l.admit("imu", stamped(1, 1), t, t).accepted());
  l.pin();
  const Admission s = l.admit("imu", stamped(2, 1), t, t);
  EXPECT_EQ(s.verdict, LinkVerdict::kIdentityChanged);
  EXPECT_EQ(s.eventKind, "session_changed");
  EXPECT_EQ(l.alarm(), "marker: session changed from 1 to 2 during tracking");
  EXPECT_EQ(l.sessionId(), 1u) << "not adopted";
  EXPECT_EQ(l.admit("imu", stamped(2, 2), t, t).verdict, LinkVerdict::kIdentityChanged) << "and it stays refused";
  EXPECT_EQ(l.restarts(), 0u);
  v1::LinkStatus st;
  l.fill(&st, t, 150 * kNsPerMs);
  EXPECT_FALSE(st.connected());
  EXPECT_EQ(st.alarm(), l.alarm());
  // Health of the other identity is not taken either.
  EXPECT_EQ(l.observe("health", stamped(2, 1), t, false), LinkVerdict::kRejected);
  l.unpin();
  EXPECT_TRUE(l.alarm().empty());
  const Admission adopted = l.admit("imu", stamped(2, 3), t, t);
  EXPECT_EQ(adopted.verdict, LinkVerdict::kRestarted);
  EXPECT_EQ(adopted.eventKind, "device_restart");
  EXPECT_EQ(l.sessionId(), 2u);

  DeviceLink m("marker");
  ASSERT_TRUE(m.admit("imu", stamped(1, 1), t, t).accepted());
  m.pin();
  const Admission id = m.admit("imu", stamped(1, 2, "rogue"), t, t);
  EXPECT_EQ(id.eventKind, "device_id_changed");
  EXPECT_EQ(m.alarm(), "marker: device id changed from 'marker-07' to 'rogue' during tracking");
}

TEST(DeviceLinkGuard, AnAuthenticatedDevicesNewSessionWhilePinnedIsARestartButANewIdStaysAnAlarm) {
  // Under CURVE only the holder of the device's secret key reaches the link:
  // a new session is that device rebooting, which must not end navigation.
  const TimeNs t = kNsPerSec;
  DeviceLink l("marker");
  l.setAuthenticated(true);
  ASSERT_TRUE(l.admit("imu", stamped(1, 1), t, t).accepted());
  l.pin();
  EXPECT_TRUE(l.restartsWith(stamped(2, 1)));
  const Admission restart = l.admit("imu", stamped(2, 1), t, t);
  EXPECT_EQ(restart.verdict, LinkVerdict::kRestarted);
  EXPECT_EQ(restart.eventKind, "device_restart") << "still a security event, for the audit log";
  EXPECT_TRUE(l.alarm().empty());
  EXPECT_EQ(l.sessionId(), 2u);
  EXPECT_EQ(l.restarts(), 1u);
  EXPECT_TRUE(l.pinned()) << "the new session is pinned in turn";

  EXPECT_FALSE(l.restartsWith(stamped(3, 1, "marker-08")));
  const Admission other = l.admit("imu", stamped(3, 1, "marker-08"), t, t);
  EXPECT_EQ(other.verdict, LinkVerdict::kIdentityChanged);
  EXPECT_EQ(other.eventKind, "device_id_changed");
  EXPECT_FALSE(l.alarm().empty());

  DeviceLink plain("marker");  // plaintext: anyone can claim the session
  ASSERT_TRUE(plain.admit("imu", stamped(1, 1), t, t).accepted());
  plain.pin();
  EXPECT_FALSE(plain.restartsWith(stamped(2, 1)));
  EXPECT_EQ(plain.admit("imu", stamped(2, 1), t, t).verdict, LinkVerdict::kIdentityChanged);
}

TEST(EventLimiter, OnePerKindAndPeriodAndTheRestIsCounted) {
  EventLimiter e(kNsPerSec);
  uint64_t held = 99;
  EXPECT_TRUE(e.allow("timestamp_rejected", 0, &held));
  EXPECT_EQ(held, 0u);
  for (int i = 1; i <= 50; ++i) EXPECT_FALSE(e.allow("timestamp_rejected", i * kNsPerMs, &held));
  EXPECT_TRUE(e.allow("sequence_jump", 10 * kNsPerMs, &held)) << "another kind has its own budget";
  EXPECT_TRUE(e.allow("timestamp_rejected", kNsPerSec, &held));
  EXPECT_EQ(held, 50u);
}

TEST(ClockSync, KeepsTheProbeWithTheSmallestRoundTrip) {
  ClockSync c;
  // Device clock = host + 5 ms. Probe 1: slow return path (RTT 10 ms, asymmetric).
  c.addProbe(0, msToNs(6), msToNs(6), msToNs(10), 1);
  // Probe 2: symmetric 1 ms round trip.
  c.addProbe(msToNs(100), msToNs(105) + msToNs(0.5), msToNs(105) + msToNs(0.5), msToNs(101), 1);
  const auto e = c.estimate();
  ASSERT_TRUE(e.valid);
  EXPECT_TRUE(e.fromProbes);
  EXPECT_NEAR(nsToMs(e.offsetNs), 5.0, 1e-6);
  EXPECT_NEAR(nsToMs(e.uncertaintyNs), 0.5, 1e-6);
  EXPECT_EQ(c.toHost(msToNs(205)), msToNs(200));
}

TEST(ClockSync, UsesAOneWayBoundUntilTheFirstProbe) {
  ClockSync c;
  EXPECT_FALSE(c.estimate().valid);
  // Bounds (publish - receive) 3, 4.5, 4 and 2 ms: the offset minus each
  // message's transit; the third largest stands for the shortest transit.
  c.observeOneWay(msToNs(1000), msToNs(997));
  c.observeOneWay(msToNs(1010), msToNs(1005.5));
  c.observeOneWay(msToNs(1020), msToNs(1016));
  c.observeOneWay(msToNs(1030), msToNs(1028));
  const auto e = c.estimate();
  ASSERT_TRUE(e.valid);
  EXPECT_FALSE(e.fromProbes);
  EXPECT_NEAR(nsToMs(e.offsetNs), 3.0, 1e-6);
  c.reset();
  EXPECT_FALSE(c.estimate().valid);
}

// One-way observations every 10 ms of a device 7 ms ahead of the host, with
// a transit of 1 ms, from host time `from` for `count` samples.
TimeNs observeHonest(ClockSync& c, TimeNs from, int count, TimeNs offset = msToNs(7)) {
  TimeNs t = from;
  for (int i = 0; i < count; ++i, t += msToNs(10)) c.observeOneWay(t - msToNs(1) + offset, t);
  return t;
}

TEST(ClockSync, OneFarFuturePublishTimeDoesNotMoveTheOneWayBound) {
  ClockSync c;
  TimeNs t = observeHonest(c, kNsPerSec, 50);
  ASSERT_NEAR(nsToMs(c.estimate().offsetNs), 6.0, 1e-6);
  // The largest bound ever seen would make every later sample 10 s old.
  c.observeOneWay(t + 10 * kNsPerSec, t);
  EXPECT_NEAR(nsToMs(c.estimate().offsetNs), 6.0, 1e-6);
  // Even a few of them (fewer than the rank) change nothing.
  c.observeOneWay(t + 300 * kNsPerMs, t + msToNs(1));
  EXPECT_NEAR(nsToMs(c.estimate().offsetNs), 6.0, 1e-6);
  t = observeHonest(c, t + msToNs(10), 10);
  EXPECT_NEAR(nsToMs(c.estimate().offsetNs), 6.0, 1e-6);
}

TEST(ClockSync, WhatPoisonsTheOneWayBoundLeavesWithItsWindow) {
  ClockSyncOptions o;
  o.oneWayWindow = kNsPerSec;
  ClockSync c(o);
  TimeNs t = observeHonest(c, kNsPerSec, 50);
  // A burst of bad publish times (more than the rank ignores) moves it...
  for (int i = 0; i < 5; ++i) c.observeOneWay(t + 400 * kNsPerMs, t + i);
  EXPECT_GT(nsToMs(c.estimate().offsetNs), 390.0);
  // ... until they are older than the window.
  t = observeHonest(c, t + msToNs(10), 99);
  EXPECT_GT(nsToMs(c.estimate().offsetNs), 390.0) << "still within the window";
  observeHonest(c, t, 5);
  EXPECT_NEAR(nsToMs(c.estimate().offsetNs), 6.0, 1e-6);
}

TEST(ClockSync, StepsOfTheEstimateAreReportedOnceAndJitterIsNot) {
  ClockSync c;
  EXPECT_FALSE(c.takeChange().has_value()) << "nothing learnt yet";
  TimeNs t = observeHonest(c, kNsPerSec, 20);
  auto first = c.takeChange();
  ASSERT_TRUE(first.has_value());
  EXPECT_FALSE(first->wasValid);
  EXPECT_EQ(first->describe(), "offset +6.0 ms (one-way bound)");
  t = observeHonest(c, t, 20, msToNs(9));  // 2 ms of jitter: below the report step
  EXPECT_FALSE(c.takeChange().has_value());
  EXPECT_EQ(c.steps(), 0u);
  // The device clock stepped by 800 ms: re-learnt after a reset, and reported across it.
  c.reset();
  observeHonest(c, t, 5, msToNs(807));
  auto step = c.takeChange();
  ASSERT_TRUE(step.has_value());
  EXPECT_TRUE(step->wasValid);
  EXPECT_EQ(step->describe(), "offset +6.0 ms (one-way bound) -> +806.0 ms (one-way bound)");
  EXPECT_FALSE(c.takeChange().has_value());
  EXPECT_EQ(c.steps(), 1u);
  // Probes taking over are a change of source.
  c.addProbe(t, t + msToNs(806.5), t + msToNs(806.5), t + msToNs(1), 1);
  auto probes = c.takeChange();
  ASSERT_TRUE(probes.has_value());
  EXPECT_TRUE(probes->toProbes);
}

TEST(StateStore, RoundTripsEveryRecordAtomically) {
  const auto dir = freshDir("roundtrip");
  auto s = StateStore::open(dir, {});
  ASSERT_TRUE(s.ok()) << s.error().describe();
  v1::CalibrationRecord cal;
  cal.mutable_result()->set_marker_id("7");
  toProto(Quat(expSO3(Vec3(0.1, 0.2, 0.3))), cal.mutable_result()->mutable_q_a_i());
  cal.mutable_result()->set_residual_deg(0.4);
  cal.set_created_unix_s(unixSeconds());
  ASSERT_TRUE(s->saveCalibration(cal).ok());
  auto l = s->loadCalibration();
  ASSERT_TRUE(l.record.has_value()) << l.problem;
  EXPECT_DOUBLE_EQ(l.record->result().residual_deg(), 0.4);
  EXPECT_EQ(l.record->format(), 1u);
  EXPECT_EQ(l.record->integrity().key_id(), s->keyId());
  EXPECT_EQ(StateStore::digest(*l.record), StateStore::digest(cal));  // the tag and format do not change the digest
  StateOptions other;
  other.markerId = "8";
  EXPECT_FALSE(StateStore::open(dir, other)->loadCalibration().record.has_value());
  EXPECT_TRUE(StateStore::open(dir, other)->loadCalibration().problem.empty());  // absent is not a problem
  ASSERT_TRUE(s->removeCalibration().ok());
  ASSERT_TRUE(s->removeCalibration().ok());
  EXPECT_FALSE(s->loadCalibration().record.has_value());
  std::filesystem::remove_all(dir);
}

TEST(StateStore, TheHostKeyIsCreatedPrivateAndKept) {
  const auto dir = freshDir("key");
  auto a = StateStore::open(dir, {});
  ASSERT_TRUE(a.ok());
  const auto mode = std::filesystem::status(dir / "state.key").permissions();
  EXPECT_EQ(mode & (std::filesystem::perms::group_all | std::filesystem::perms::others_all), std::filesystem::perms::none);
  EXPECT_EQ(StateStore::open(dir, {})->keyId(), a->keyId());
  std::filesystem::permissions(dir / "state.key", std::filesystem::perms::others_read, std::filesystem::perm_options::add);
  auto refused = StateStore::open(dir, {});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().message.find("chmod"), std::string::npos) << refused.error().message;
  std::filesystem::remove_all(dir);
}

TEST(StateStore, CorruptOrInvalidFilesAreReportedNotFatal) {
  const auto dir = freshDir("corrupt");
  auto s = StateStore::open(dir, {});
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE(writeFileAtomic(s->trackingPath(), "garbage{").ok());
  auto t = s->loadTracking();
  EXPECT_FALSE(t.record.has_value());
  EXPECT_NE(t.problem.find("tracking.json"), std::string::npos);
  // Valid JSON, but unsigned (as written before the tags).
  ASSERT_TRUE(writeFileAtomic(s->registrationPath(),
                              R"({"format": 1, "result": {"q_r_p": {"w": 3, "x": 0, "y": 0, "z": 0}}})")
                  .ok());
  auto r = s->loadRegistration();
  EXPECT_FALSE(r.record.has_value());
  EXPECT_NE(r.problem.find("no integrity tag"), std::string::npos) << r.problem;
  // The store refuses to save what it would refuse to load.
  v1::RegistrationRecord bad;
  bad.set_marker_id("7");
  bad.set_calibration_digest("x");
  bad.mutable_result()->mutable_q_r_p()->set_w(3);
  EXPECT_FALSE(s->saveRegistration(bad).ok());
  std::filesystem::remove_all(dir);
}

TEST(StateStore, EscapesForTheJournal) {
  EXPECT_EQ(escapeForLog("ok \\"), "ok \\x5c");
  EXPECT_EQ(escapeForLog(std::string("a\n\x00\x1b", 4)), "a\\x0a\\x00\\x1b");
  EXPECT_EQ(escapeForLog(std::string(10, 'y'), 4), "yyyy... (10 bytes)");
}

TEST(DaemonConfig, DefaultsMatchTheWireContract) {
  auto c = readDaemonConfig(emptyToml());
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->tracker.data, "tcp://localhost:5550");
  EXPECT_EQ(c->marker.data, "tcp://localhost:5551");
  EXPECT_EQ(c->tracker.control, "tcp://localhost:5552");
  EXPECT_EQ(c->marker.control, "tcp://localhost:5553");
  EXPECT_EQ(c->navEndpoint, "tcp://*:5560");
  EXPECT_EQ(c->commandEndpoint, "tcp://127.0.0.1:5561");  // loopback unless configured (DESIGN §7)
  EXPECT_EQ(c->security.mode, LinkSecurityMode::kCurve);  // plaintext only when asked for
  EXPECT_DOUBLE_EQ(c->staleTimeoutMs, 150.0);
}

TEST(DaemonConfig, ReadsTheStateAndAuditKeys) {
  auto doc = parseToml("[state]\nt0_max_age_h = 6.5\nsame_boot_only = true\nkey_file = \"/etc/paonav/state.key\"\n"
                       "[audit]\nfile = \"/var/log/paonav/audit.jsonl\"\nmax_bytes = 65536\nkeep = 2\n",
                       "t.toml");
  ASSERT_TRUE(doc.ok());
  auto c = readDaemonConfig(*doc);
  ASSERT_TRUE(c.ok()) << c.error().describe();
  EXPECT_DOUBLE_EQ(c->t0MaxAgeH, 6.5);
  EXPECT_TRUE(c->sameBootOnly);
  EXPECT_EQ(c->stateKeyFile, "/etc/paonav/state.key");
  EXPECT_EQ(c->auditFile, "/var/log/paonav/audit.jsonl");
  EXPECT_EQ(c->auditMaxBytes, 65536);
  EXPECT_EQ(c->auditKeep, 2);
  auto defaults = readDaemonConfig(emptyToml());
  EXPECT_DOUBLE_EQ(defaults->t0MaxAgeH, 12.0);
  auto bad = parseToml("[state]\nt0_max_age_h = 0\n", "t.toml");
  auto r = readDaemonConfig(*bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("state.t0_max_age_h"), std::string::npos) << r.error().message;
}

TEST(DaemonConfig, SecurityKeysAreReadAndABadModeIsNamed) {
  auto doc = parseToml("[security]\nmode = \"plaintext\"\nsecret_key = \"a.key\"\nallow_list = \"c.toml\"\n"
                       "tracker_key = \"t.pub\"\nmarker_key = \"m.pub\"\n", "s.toml");
  ASSERT_TRUE(doc.ok());
  auto c = readDaemonConfig(*doc);
  ASSERT_TRUE(c.ok()) << c.error().message;
  EXPECT_EQ(c->security.mode, LinkSecurityMode::kPlaintext);
  EXPECT_EQ(c->security.secretKey, "a.key");
  EXPECT_EQ(c->security.allowList, "c.toml");
  EXPECT_EQ(c->trackerKey, "t.pub");
  EXPECT_EQ(c->markerKey, "m.pub");
  auto bad = parseToml("[security]\nmode = \"none\"\n", "s.toml");
  ASSERT_TRUE(bad.ok());
  auto b = readDaemonConfig(*bad);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("security.mode"), std::string::npos) << b.error().message;
}

TEST(DaemonConfig, ErrorsNameTheKey) {
  auto doc = parseToml("[input]\nstale_timeout_ms = -3\n", "t.toml");
  ASSERT_TRUE(doc.ok());
  auto c = readDaemonConfig(*doc);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("input.stale_timeout_ms"), std::string::npos) << c.error().message;
  auto share = parseToml("[input]\nreject_window = 20\nreject_share = 0.5\n", "t.toml");
  auto c3 = readDaemonConfig(*share);
  ASSERT_TRUE(c3.ok()) << c3.error().describe();
  EXPECT_EQ(c3->rejectWindow, 20);
  EXPECT_DOUBLE_EQ(c3->rejectShare, 0.5);
  auto noShare = readDaemonConfig(*parseToml("[input]\nreject_share = 0\n", "t.toml"));
  ASSERT_FALSE(noShare.ok()) << "a share of 0 would flag every refusal";
  EXPECT_NE(noShare.error().message.find("input.reject_share"), std::string::npos) << noShare.error().message;
  auto typo = parseToml("[plan]\nsidee = \"left\"\n", "t.toml");
  auto c2 = readDaemonConfig(*typo);
  ASSERT_FALSE(c2.ok());
  EXPECT_NE(c2.error().message.find("sidee"), std::string::npos) << c2.error().message;
}

TEST(DeployedConfig, TheExampleFileParsesWithEveryOptionSet) {
  auto text = readFile(std::filesystem::path(PAONAV_SOURCE_DIR) / "deploy/config/paonavd.toml");
  ASSERT_TRUE(text.ok());
  // Uncomment every "# key = value" line: all documented options must be real.
  std::string all;
  std::istringstream in(*text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("# ", 0) == 0 && line.find(" = ") != std::string::npos && line[2] >= 'a' && line[2] <= 'z')
      line = line.substr(2);
    all += line + "\n";
  }
  auto doc = parseToml(all, "paonavd.toml");
  ASSERT_TRUE(doc.ok()) << doc.error().message;
  auto c = readDaemonConfig(*doc);
  EXPECT_TRUE(c.ok()) << c.error().message;
}

std::filesystem::path writeIntrinsics(const std::filesystem::path& dir, int w, int h) {
  const auto p = dir / "camera.yaml";
  cv::FileStorage fs(p.string(), cv::FileStorage::WRITE);
  fs << "image_width" << w << "image_height" << h;
  fs << "camera_matrix" << (cv::Mat_<double>(3, 3) << 900, 0, 640, 0, 905, 360, 0, 0, 1);
  fs << "distortion_coefficients" << (cv::Mat_<double>(1, 5) << 0.1, -0.2, 0.001, 0.002, 0.05);
  fs.release();
  return p;
}

TEST(IntrinsicsFile, ReadsOpenCvYaml) {
  const auto dir = freshDir("intr");
  auto in = loadIntrinsicsFile(writeIntrinsics(dir, 1280, 720));
  ASSERT_TRUE(in.ok()) << in.error().message;
  EXPECT_EQ(in->width, 1280);
  EXPECT_DOUBLE_EQ(in->fy, 905);
  EXPECT_DOUBLE_EQ(in->dist[4], 0.05);
  EXPECT_FALSE(loadIntrinsicsFile(dir / "missing.yaml").ok());
  ASSERT_TRUE(writeFileAtomic(dir / "bad.yaml", "%YAML:1.0\n---\nimage_width: 3\n").ok());
  EXPECT_FALSE(loadIntrinsicsFile(dir / "bad.yaml").ok());
  std::filesystem::remove_all(dir);
}

// Found by intrinsics_fuzz: OpenCV allocates what a matrix header declares
// before reading its data, so a garbled "rows" asked for gigabytes.
TEST(IntrinsicsFile, AMatrixDeclaringAHugeSizeIsRefusedBeforeItIsAllocated) {
  const auto dir = freshDir("intr-huge");
  const std::string head = "%YAML:1.0\n---\nimage_width: 1280\nimage_height: 720\n";
  const std::string k = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                        "   data: [ 900., 0., 640., 0., 905., 360., 0., 0., 1. ]\n";
  ASSERT_TRUE(writeFileAtomic(dir / "k.yaml", head + "camera_matrix: !!opencv-matrix\n   rows: 100000000\n"
                                                     "   cols: 3\n   dt: d\n   data: [ 1., 2., 3. ]\n").ok());
  auto bigK = loadIntrinsicsFile(dir / "k.yaml");
  ASSERT_FALSE(bigK.ok());
  EXPECT_NE(bigK.error().message.find("camera_matrix is not 3x3"), std::string::npos) << bigK.error().message;
  ASSERT_TRUE(writeFileAtomic(dir / "d.yaml", head + k + "distortion_coefficients: !!opencv-matrix\n"
                                                         "   rows: 1\n   cols: 200000000\n   dt: d\n"
                                                         "   data: [ 0., 0., 0., 0., 0. ]\n").ok());
  auto bigD = loadIntrinsicsFile(dir / "d.yaml");
  ASSERT_FALSE(bigD.ok());
  EXPECT_NE(bigD.error().message.find("more than 14 values"), std::string::npos) << bigD.error().message;
  ASSERT_TRUE(writeFileAtomic(dir / "ok.yaml", head + k).ok());
  EXPECT_TRUE(loadIntrinsicsFile(dir / "ok.yaml").ok());
  std::filesystem::remove_all(dir);
}

// Found by intrinsics_fuzz: OpenCV 4.6's XML parser dereferences NULL on the
// first file and its YAML parser never returns on the second; only text in
// the layout OpenCV writes reaches them.
TEST(IntrinsicsFile, DamagedFilesAreRefusedBeforeOpenCvsParsersSeeThem) {
  const auto dir = freshDir("intr-damaged");
  ASSERT_TRUE(writeFileAtomic(dir / "camera.xml", "<?xml vgrsion=").ok());
  auto xml = loadIntrinsicsFile(dir / "camera.xml");
  ASSERT_FALSE(xml.ok());
  EXPECT_NE(xml.error().message.find("camera.xml: line 1 "), std::string::npos) << xml.error().message;
  ASSERT_TRUE(writeFileAtomic(dir / "loop.yaml", "%YAML:1.0\n---mr_at:1\n-0.--mr_at: d\n1.\xff\xff\xff" "0e").ok());
  auto loop = loadIntrinsicsFile(dir / "loop.yaml");
  ASSERT_FALSE(loop.ok());
  EXPECT_NE(loop.error().message.find("loop.yaml: line 2 "), std::string::npos) << loop.error().message;
  std::filesystem::remove_all(dir);
}

TEST(IntrinsicsFile, ScalesToAnotherSizeOfTheSameAspectOrRefuses) {
  CameraIntrinsics c;
  c.fx = 1000;
  auto half = fitIntrinsics(c, 640, 360, true);
  ASSERT_TRUE(half.ok());
  EXPECT_DOUBLE_EQ(half->fx, 500);
  auto crop = fitIntrinsics(c, 640, 480, true);
  ASSERT_FALSE(crop.ok());
  EXPECT_NE(crop.error().message.find("640x480"), std::string::npos);
  EXPECT_FALSE(fitIntrinsics(c, 640, 360, false).ok());
  EXPECT_TRUE(fitIntrinsics(c, 1280, 720, false).ok());
}

TEST(JpegDecoder, DecodesGrayJpegAndRefusesGarbage) {
  const int w = 64, h = 32;
  std::vector<uint8_t> img(static_cast<size_t>(w * h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img[static_cast<size_t>(y * w + x)] = static_cast<uint8_t>(x * 4);
  tjhandle enc = tjInitCompress();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  ASSERT_EQ(tjCompress2(enc, img.data(), w, w, h, TJPF_GRAY, &out, &size, TJSAMP_GRAY, 95, 0), 0);
  const std::string jpeg(reinterpret_cast<char*>(out), size);
  tjFree(out);
  tjDestroy(enc);
  JpegDecoder d;
  GrayImage g;
  ASSERT_TRUE(d.decode(jpeg, &g).ok());
  EXPECT_EQ(g.width, w);
  EXPECT_EQ(g.height, h);
  EXPECT_NEAR(g.pixels[static_cast<size_t>(10 * w + 20)], 80, 4);
  EXPECT_FALSE(d.decode("not a jpeg", &g).ok());
  EXPECT_FALSE(d.decode(jpeg.substr(0, 10), &g).ok());
  EXPECT_FALSE(d.decode(jpeg, &g, 100).ok());  // larger than the pixel limit
}

// A progressive JPEG can hold any number of scans, each a pass over the
// whole image: refused from its headers, before any decoding; a baseline one
// reports its size from the headers alone.
TEST(JpegDecoder, AProgressiveJpegIsRefusedBeforeDecoding) {
  const int w = 64, h = 32;
  std::vector<uint8_t> img(static_cast<size_t>(w * h), 100);
  auto encode = [&](int flags) {
    tjhandle enc = tjInitCompress();
    unsigned char* out = nullptr;
    unsigned long size = 0;
    EXPECT_EQ(tjCompress2(enc, img.data(), w, w, h, TJPF_GRAY, &out, &size, TJSAMP_GRAY, 90, flags), 0);
    std::string jpeg(reinterpret_cast<char*>(out), size);
    tjFree(out);
    tjDestroy(enc);
    return jpeg;
  };
  JpegDecoder d;
  auto baseline = d.inspect(encode(0));
  ASSERT_TRUE(baseline.ok()) << baseline.error().describe();
  EXPECT_EQ(baseline->width, w);
  EXPECT_EQ(baseline->height, h);
  const std::string progressive = encode(TJFLAG_PROGRESSIVE);
  auto info = d.inspect(progressive);
  ASSERT_FALSE(info.ok());
  EXPECT_NE(info.error().message.find("progressive"), std::string::npos) << info.error().message;
  GrayImage g;
  EXPECT_FALSE(d.decode(progressive, &g).ok());
  EXPECT_FALSE(d.inspect(std::string("\xff\xd8\xff\xda\x00\x02", 6)).ok());  // a scan before any frame header
}

}  // namespace
}  // namespace paonav::daemon

namespace paonav::daemon {
namespace {

TEST(FrameTiming, ARollingShutterFrameIsTimedAtTheMarkersRows) {
  const RowTiming t{22'000.0, 360.0, 720};  // 720p at ~60 fps, stamped at the centre row
  EXPECT_EQ(markerRowTime(1'000'000'000, t, 600.0), 1'000'000'000 + 240 * 22'000);
  EXPECT_EQ(markerRowTime(1'000'000'000, t, 60.0), 1'000'000'000 - 300 * 22'000);
  EXPECT_EQ(markerRowTime(1'000'000'000, t, 360.0), 1'000'000'000);
}

TEST(FrameTiming, WithoutUsableRowTimingTheFrameKeepsItsTime) {
  const TimeNs f = 5'000'000'000;
  EXPECT_EQ(markerRowTime(f, {22'000.0, 360.0, 720}, std::nullopt), f) << "no marker row known yet";
  EXPECT_EQ(markerRowTime(f, {0.0, 360.0, 720}, 100.0), f) << "global shutter / simulation";
  EXPECT_EQ(markerRowTime(f, {5e6, 360.0, 720}, 100.0), f) << "a 5 ms row time is a broken header";
  EXPECT_EQ(markerRowTime(f, {std::nan(""), 360.0, 720}, 100.0), f);
  EXPECT_EQ(markerRowTime(f, {22'000.0, -5.0, 720}, 100.0), f) << "capture row outside the frame";
  EXPECT_EQ(markerRowTime(f, {22'000.0, 360.0, 720}, 900.0), f) << "marker row outside the frame";
  EXPECT_EQ(markerRowTime(f, {22'000.0, 360.0, 720}, std::numeric_limits<double>::infinity()), f);
}

}  // namespace
}  // namespace paonav::daemon
