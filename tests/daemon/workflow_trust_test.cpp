// Protected state (issue 11): state files refused at start when tampered,
// signed by another key, dated 1970 / expired / in the future, out of range,
// of another marker or another calibration; persistence all or nothing
// (set_target and reset whose file operations fail); --force while tracking.
#include <gtest/gtest.h>
#include <sodium.h>

#include <cmath>
#include <google/protobuf/io/coded_stream.h>
#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <nlohmann/json.hpp>

#include "paonav/common/atomic_file.h"
#include "workflow_fixture.h"

namespace paonav::daemon {
namespace {

class WorkflowStateTest : public WorkflowTest {
 protected:
  void startTracking() {
    ASSERT_EQ(runCalibration().code(), v1::REPLY_CODE_OK);
    ASSERT_EQ(runRegistration().code(), v1::REPLY_CODE_OK);
    ASSERT_EQ(runTrack().code(), v1::REPLY_CODE_OK);
    ASSERT_TRUE(wf_->tracking());
  }
  v1::TrackingReferenceRecord savedTracking() const {
    v1::TrackingReferenceRecord r;
    EXPECT_TRUE(fromJson(*readFile(dir_ / "tracking.json"), &r).ok());
    return r;
  }
  // The tag as the host computes it (the format of state.proto), written
  // here independently so that a record with content the store would refuse
  // to save can still carry a valid tag.
  void writeSignedTracking(v1::TrackingReferenceRecord r) {
    const auto key = *readFile(dir_ / "state.key");
    ASSERT_EQ(key.size(), 32u);
    r.clear_integrity();
    r.set_format(1);
    std::string bytes = r.GetDescriptor()->full_name();
    bytes.push_back('\0');
    std::string body;
    {
      google::protobuf::io::StringOutputStream sos(&body);
      google::protobuf::io::CodedOutputStream cos(&sos);
      cos.SetSerializationDeterministic(true);
      r.SerializeToCodedStream(&cos);
    }
    bytes += body;
    unsigned char mac[crypto_auth_hmacsha256_BYTES];
    crypto_auth_hmacsha256(mac, reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(),
                           reinterpret_cast<const unsigned char*>(key.data()));
    static const char* hex = "0123456789abcdef";
    std::string tag;
    for (unsigned char c : mac) {
      tag.push_back(hex[c >> 4]);
      tag.push_back(hex[c & 15]);
    }
    r.mutable_integrity()->set_key_id(savedTracking().integrity().key_id());
    r.mutable_integrity()->set_hmac_sha256(tag);
    ASSERT_TRUE(writeFileAtomic(dir_ / "tracking.json", *toJson(r, true)).ok());
  }
  // Restarts and expects the t0 to be refused with a note containing `why`.
  void expectRefusedAtStart(const std::string& why) {
    make();
    EXPECT_FALSE(wf_->tracking());
    EXPECT_TRUE(wf_->registered());  // only the t0 file was touched
    bool found = false;
    for (const auto& n : notes_) {
      if (n.refused && n.text.find("tracking.json") != std::string::npos && n.text.find(why) != std::string::npos) found = true;
      for (char c : n.text) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << "raw byte in a note: " << n.text;
    }
    EXPECT_TRUE(found) << "no refusal naming '" << why << "' in: " << (notes_.empty() ? "" : notes_.back().text);
  }
};

TEST_F(WorkflowStateTest, AnUntouchedStateResumes) {
  startTracking();
  make();
  EXPECT_TRUE(wf_->tracking()) << (notes_.empty() ? "" : notes_.back().text);
}

TEST_F(WorkflowStateTest, OneDigitChangedIsRefusedAtStart) {
  startTracking();
  std::string text = *readFile(dir_ / "tracking.json");
  const auto at = text.find("\"native_inclination_deg\": 52");
  ASSERT_NE(at, std::string::npos) << text;
  text[at + std::string("\"native_inclination_deg\": 5").size()] = '3';  // 52 -> 53: still a valid plan
  ASSERT_TRUE(writeFileAtomic(dir_ / "tracking.json", text).ok());
  expectRefusedAtStart("integrity tag does not match");
}

TEST_F(WorkflowStateTest, AStrippedTagIsRefusedAtStart) {
  startTracking();
  auto r = savedTracking();
  r.clear_integrity();
  ASSERT_TRUE(writeFileAtomic(dir_ / "tracking.json", *toJson(r, true)).ok());
  expectRefusedAtStart("no integrity tag");
}

TEST_F(WorkflowStateTest, ATagFromAnotherKeyIsRefusedAtStart) {
  startTracking();
  StateOptions other;
  other.keyFile = dir_ / "other.key";
  auto store = StateStore::open(dir_, other);
  ASSERT_TRUE(store.ok());
  ASSERT_TRUE(store->saveTracking(savedTracking()).ok());
  expectRefusedAtStart("signed with key " + store->keyId());
}

TEST_F(WorkflowStateTest, A1970DatedT0IsRefused) {
  startTracking();
  auto r = savedTracking();
  r.set_created_unix_s(0);
  writeSignedTracking(r);
  expectRefusedAtStart("before 2020");
}

TEST_F(WorkflowStateTest, AnExpiredT0IsRefused) {
  startTracking();
  const int64_t now = unixSeconds();
  stateOptions_.t0MaxAgeS = 12 * 3600;
  stateOptions_.unixNow = [now] { return now + 12 * 3600 + 60; };
  expectRefusedAtStart("expired");
}

TEST_F(WorkflowStateTest, AT0ThatExpiresWhileRunningIsNotLive) {
  // The age limit must not depend on the daemon restarting: one left
  // tracking overnight would show the last patient's t0 as live.
  auto now = std::make_shared<int64_t>(unixSeconds());
  stateOptions_.t0MaxAgeS = 12 * 3600;
  stateOptions_.unixNow = [now] { return *now; };
  make();
  startTracking();
  auto nav = wf_->navState(t_, {});
  ASSERT_TRUE(nav.live()) << nav.reason();
  *now += 12 * 3600 + 60;
  nav = wf_->navState(t_, {});
  EXPECT_TRUE(wf_->tracking());  // nothing forgotten: the surgeon decides
  EXPECT_FALSE(nav.live());
  EXPECT_NE(nav.reason().find("t0 taken 721 min ago"), std::string::npos) << nav.reason();
}

TEST_F(WorkflowStateTest, AFutureDatedT0IsRefused) {
  startTracking();
  auto r = savedTracking();
  r.set_created_unix_s(unixSeconds() + 365 * 24 * 3600);
  writeSignedTracking(r);
  expectRefusedAtStart("in the future");
}

TEST_F(WorkflowStateTest, AnOutOfRangeOrNanTargetIsRefusedEvenWithAValidTag) {
  startTracking();
  for (double bad : {999.0, std::nan("")}) {
    auto r = savedTracking();
    r.set_has_target(true);
    r.mutable_target_radiographic()->set_inclination_deg(bad);
    r.mutable_target_radiographic()->set_anteversion_deg(10);
    writeSignedTracking(r);
    expectRefusedAtStart("target not finite or out of range");
    startTracking();
  }
}

TEST_F(WorkflowStateTest, ANonUnitReferenceQuaternionIsRefused) {
  startTracking();
  auto r = savedTracking();
  r.mutable_q_c_p()->set_w(3.0);
  writeSignedTracking(r);
  expectRefusedAtStart("not a finite unit quaternion");
}

TEST_F(WorkflowStateTest, AT0OfAnotherMarkerIsRefused) {
  startTracking();
  auto r = savedTracking();
  r.set_marker_id("9");
  writeSignedTracking(r);
  expectRefusedAtStart("made with marker 9");
}

TEST_F(WorkflowStateTest, AT0FromAnotherBootIsRefusedOnlyWhenConfigured) {
  stateOptions_.bootId = "boot-a";
  startTracking();
  stateOptions_.bootId = "boot-b";
  make();
  EXPECT_TRUE(wf_->tracking());  // a power cut must not end the surgery's navigation
  stateOptions_.sameBootOnly = true;
  expectRefusedAtStart("another boot");
}

TEST_F(WorkflowStateTest, ARegistrationOfAnotherCalibrationIsRefused) {
  startTracking();
  // A valid, signed calibration replaces the one the registration and t0 were made with.
  v1::CalibrationRecord cal;
  ASSERT_TRUE(fromJson(*readFile(dir_ / "calibration" / "marker-7.json"), &cal).ok());
  toProto(Quat(expSO3(Vec3(0.1, 0.2, 0.3))), cal.mutable_result()->mutable_q_a_i());
  auto store = StateStore::open(dir_, stateOptions_);
  ASSERT_TRUE(store->saveCalibration(cal).ok());
  make();
  EXPECT_TRUE(wf_->calibrated());
  EXPECT_FALSE(wf_->registered());
  EXPECT_FALSE(wf_->tracking());
}

TEST_F(WorkflowStateTest, CorruptContentIsReportedEscapedAndLengthLimited) {
  startTracking();
  ASSERT_TRUE(writeFileAtomic(dir_ / "tracking.json", std::string("\x01\x1b[2J") + std::string(5000, 'x')).ok());
  expectRefusedAtStart("\\x01\\x1b[2J");
  for (const auto& n : notes_) EXPECT_LT(n.text.size(), 1000u);
}

TEST_F(WorkflowStateTest, ATargetWhoseSaveFailsIsRefusedAndNotApplied) {
  bool failWrites = false;
  stateOptions_.writeFile = [&](const std::filesystem::path& p, std::string_view text) -> Status {
    if (failWrites) return Error(ErrorCode::kIo, "disk full (test)");
    return writeFileAtomic(p, text);
  };
  make();
  startTracking();
  const auto before = *readFile(dir_ / "tracking.json");
  failWrites = true;
  const auto r = send([](v1::Command* c) {
    c->mutable_set_target()->set_inclination_deg(40);
    c->mutable_set_target()->set_anteversion_deg(18);
  });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_FAILED) << r.message();
  EXPECT_NE(r.message().find("not applied"), std::string::npos) << r.message();
  EXPECT_FALSE(wf_->navState(t_, {}).has_target());
  EXPECT_EQ(*readFile(dir_ / "tracking.json"), before);
  failWrites = false;
  make();
  EXPECT_FALSE(wf_->navState(t_, {}).has_target());
}

TEST_F(WorkflowStateTest, AResetThatCannotRemoveItsFileRevokesIt) {
  bool failRemove = false;
  stateOptions_.removeFile = [&](const std::filesystem::path& p) -> Status {
    if (failRemove) return Error(ErrorCode::kIo, "cannot remove " + p.string() + " (test)");
    std::filesystem::remove(p);
    return okStatus();
  };
  make();
  startTracking();
  failRemove = true;
  const auto r = send([](v1::Command* c) {
    c->mutable_reset()->set_scope(v1::RESET_SCOPE_TRACKING);
    c->set_force(true);
  });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_OK) << r.message();
  EXPECT_NE(r.message().find("revoked"), std::string::npos) << r.message();
  EXPECT_FALSE(wf_->tracking());
  EXPECT_TRUE(std::filesystem::exists(dir_ / "tracking.json"));  // still there ...
  expectRefusedAtStart("revoked");                              // ... and never restored
}

TEST_F(WorkflowStateTest, AResetThatCannotBePersistedFailsAndKeepsMemoryAsOnDisk) {
  bool fail = false;
  stateOptions_.removeFile = [&](const std::filesystem::path& p) -> Status {
    if (fail) return Error(ErrorCode::kIo, "cannot remove " + p.string() + " (test)");
    std::filesystem::remove(p);
    return okStatus();
  };
  stateOptions_.writeFile = [&](const std::filesystem::path& p, std::string_view text) -> Status {
    if (fail) return Error(ErrorCode::kIo, "read-only (test)");
    return writeFileAtomic(p, text);
  };
  make();
  startTracking();
  fail = true;
  const auto r = send([](v1::Command* c) {
    c->mutable_reset()->set_scope(v1::RESET_SCOPE_ALL);
    c->set_force(true);
  });
  EXPECT_EQ(r.code(), v1::REPLY_CODE_FAILED) << r.message();
  EXPECT_NE(r.message().find("kept"), std::string::npos) << r.message();
  // What the daemon shows is what a restart restores: still tracking, nothing else forgotten.
  EXPECT_TRUE(wf_->tracking());
  EXPECT_TRUE(wf_->registered());
  EXPECT_TRUE(wf_->calibrated());
  fail = false;
  make();
  EXPECT_TRUE(wf_->tracking());
}

TEST_F(WorkflowStateTest, CommandsThatDiscardT0NeedForceWhileTracking) {
  startTracking();
  const auto t0 = savedTracking().created_unix_s();
  const std::vector<std::pair<const char*, std::function<void(v1::Command*)>>> commands{
      {"reset", [](v1::Command* c) { c->mutable_reset()->set_scope(v1::RESET_SCOPE_TRACKING); }},
      {"track", [](v1::Command* c) { c->mutable_track(); }},
      {"register", [](v1::Command* c) { c->mutable_register_app(); }},
      {"calibrate", [](v1::Command* c) { c->mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_START); }},
  };
  for (const auto& [name, fill] : commands) {
    const auto r = send(fill);
    EXPECT_EQ(r.code(), v1::REPLY_CODE_PRECONDITION_FAILED) << name << ": " << r.message();
    EXPECT_NE(r.message().find("tracking is active"), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("--force"), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("t0 reference"), std::string::npos) << r.message();
    EXPECT_TRUE(wf_->tracking()) << name;
    EXPECT_FALSE(wf_->calibrating()) << name;
  }
  EXPECT_EQ(savedTracking().created_unix_s(), t0);
  // set_target is what the surgeon does while tracking: no force.
  EXPECT_EQ(send([](v1::Command* c) { c->mutable_set_target()->set_inclination_deg(45); }).code(), v1::REPLY_CODE_OK);
  // With force: a new t0, then a reset.
  const auto tr = send([](v1::Command* c) {
    c->mutable_track();
    c->set_force(true);
  });
  EXPECT_EQ(tr.code(), v1::REPLY_CODE_OK) << tr.message();
  EXPECT_TRUE(savedTracking().has_target());  // the target survives a new t0
  const auto rs = send([](v1::Command* c) {
    c->mutable_reset()->set_scope(v1::RESET_SCOPE_TRACKING);
    c->set_force(true);
  });
  EXPECT_EQ(rs.code(), v1::REPLY_CODE_OK) << rs.message();
  EXPECT_FALSE(wf_->tracking());
  // Not tracking: no force needed.
  EXPECT_EQ(send([](v1::Command* c) { c->mutable_reset()->set_scope(v1::RESET_SCOPE_REGISTRATION); }).code(),
            v1::REPLY_CODE_OK);
}

TEST_F(WorkflowStateTest, ForcedCalibrationStartForgetsT0OnDiskToo) {
  startTracking();
  const auto r = send([](v1::Command* c) {
    c->mutable_calibrate()->set_action(v1::CALIBRATION_ACTION_START);
    c->set_force(true);
  });
  ASSERT_EQ(r.code(), v1::REPLY_CODE_OK) << r.message();
  EXPECT_FALSE(wf_->tracking());
  EXPECT_TRUE(wf_->calibrating());
  EXPECT_FALSE(std::filesystem::exists(dir_ / "tracking.json"));
}

TEST_F(WorkflowStateTest, AuditStateShowsWhatChanged) {
  startTracking();
  const auto before = wf_->auditState();
  ASSERT_EQ(send([](v1::Command* c) {
              c->mutable_set_target()->set_inclination_deg(41);
              c->mutable_set_target()->set_anteversion_deg(17);
            }).code(),
            v1::REPLY_CODE_OK);
  const auto after = wf_->auditState();
  EXPECT_TRUE(before["target"].is_null());
  EXPECT_DOUBLE_EQ(after["target"]["inclination_deg"].get<double>(), 41.0);
  EXPECT_EQ(before["t0"], after["t0"]);  // the target is audited on its own
  EXPECT_EQ(after["t0"]["side"], "right");
  EXPECT_EQ(after["calibration"]["marker_id"], "7");
}

// Adversarial review (issue 11): the t0 age is measured on the wall clock
// only. A host clock that was fast and is corrected back (an RTC set wrong, a
// bad NTP answer, an operator) gives the running t0 that much more life:
// here 13 h of tracking on the host's monotonic clock stay live.
using AdversaryWorkflowState = WorkflowStateTest;

TEST_F(AdversaryWorkflowState, AT0OutlivesItsAgeLimitWhenTheWallClockStepsBack) {
  auto now = std::make_shared<int64_t>(unixSeconds());
  stateOptions_.t0MaxAgeS = 12 * 3600;
  stateOptions_.unixNow = [now] { return *now; };
  make();
  startTracking();
  ASSERT_TRUE(wf_->navState(t_, {}).live());
  *now -= 2 * 3600;   // the wall clock is corrected back by 2 h
  *now += 13 * 3600;  // and 13 h pass
  const auto nav = wf_->navState(t_ + secToNs(13.0 * 3600.0), {});
  EXPECT_FALSE(nav.live()) << "a t0 taken 13 h ago (host monotonic time) is live: " << nav.reason();
}

}  // namespace
}  // namespace paonav::daemon
