// The audit log: one JSON object per line, append-only, rotated by size,
// rate limited per kind for security events, failures reported not thrown.
#include "paonav/daemon/audit_log.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "paonav/common/atomic_file.h"

namespace paonav::daemon {
namespace {

std::filesystem::path freshAuditDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("paonav-audit-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

std::vector<nlohmann::json> lines(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    auto j = nlohmann::json::parse(line, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << "not JSON: " << line;
    out.push_back(j);
  }
  return out;
}

TEST(AuditLog, WritesOneJsonObjectPerLineWithBothTimes) {
  const auto dir = freshAuditDir("lines");
  ManualClock clock(5 * kNsPerSec);
  {
    AuditLog log({dir / "audit" / "audit.jsonl"}, clock);
    ASSERT_TRUE(log.write("command", {{"command", "set_target"}, {"request_id", 7}, {"kind", "spoofed"}}, true).ok());
    clock.advance(kNsPerSec);
    ASSERT_TRUE(log.write("refused_key", {{"peer", std::string("10.0.0.9\xff\x01")}}, false).ok());
    EXPECT_EQ(log.written(), 2u);
  }
  {  // append-only: a new instance (a restart) adds to the same file
    AuditLog log({dir / "audit" / "audit.jsonl"}, clock);
    ASSERT_TRUE(log.write("command", {{"command", "reset"}}, true).ok());
  }
  const auto l = lines(dir / "audit" / "audit.jsonl");
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0]["kind"], "command");  // a field cannot overwrite the entry's kind
  EXPECT_EQ(l[0]["command"], "set_target");
  EXPECT_EQ(l[0]["request_id"], 7);
  EXPECT_EQ(l[0]["t_mono_ns"], 5 * kNsPerSec);
  EXPECT_GT(l[0]["t_unix_ns"].get<int64_t>(), int64_t{1577836800} * kNsPerSec);
  EXPECT_EQ(l[1]["kind"], "refused_key");
  EXPECT_EQ(l[1]["t_mono_ns"], 6 * kNsPerSec);
  EXPECT_EQ(l[2]["command"], "reset");
  std::filesystem::remove_all(dir);
}

TEST(AuditLog, RotatesBySizeKeepingN) {
  const auto dir = freshAuditDir("rotate");
  ManualClock clock(kNsPerSec);
  AuditOptions o;
  o.file = dir / "audit.jsonl";
  o.maxBytes = 1000;
  o.keep = 2;
  AuditLog log(o, clock);
  for (int i = 0; i < 60; ++i) ASSERT_TRUE(log.write("command", {{"n", i}, {"pad", std::string(40, 'p')}}, true).ok());
  EXPECT_TRUE(std::filesystem::exists(dir / "audit.jsonl"));
  EXPECT_TRUE(std::filesystem::exists(dir / "audit.jsonl.1"));
  EXPECT_TRUE(std::filesystem::exists(dir / "audit.jsonl.2"));
  EXPECT_FALSE(std::filesystem::exists(dir / "audit.jsonl.3"));
  int last = -1;
  for (const char* f : {"audit.jsonl.2", "audit.jsonl.1", "audit.jsonl"}) {
    EXPECT_LE(std::filesystem::file_size(dir / f), 1000u) << f;
    for (const auto& j : lines(dir / f)) {  // in order, none lost between the kept files
      if (last >= 0) {
        EXPECT_EQ(j["n"].get<int>(), last + 1);
      }
      last = j["n"].get<int>();
    }
  }
  EXPECT_EQ(last, 59);
  std::filesystem::remove_all(dir);
}

TEST(AuditLog, SecurityEventsAreRateLimitedPerKindCommandsNever) {
  const auto dir = freshAuditDir("limit");
  ManualClock clock(kNsPerSec);
  AuditOptions o;
  o.file = dir / "audit.jsonl";
  o.burstPerKind = 5;
  o.ratePerKindHz = 1.0;
  AuditLog log(o, clock);
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(log.write("command_malformed", {{"i", i}}, false).ok());
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(log.write("command", {{"i", i}}, true).ok());
  EXPECT_EQ(log.suppressed(), 45u);
  clock.advance(2 * kNsPerSec);
  ASSERT_TRUE(log.write("command_malformed", {{"i", 99}}, false).ok());
  const auto l = lines(o.file);
  ASSERT_EQ(l.size(), 5u + 50u + 1u);
  EXPECT_EQ(l.back()["suppressed_before"], 45);
  std::filesystem::remove_all(dir);
}

TEST(AuditLog, AWriteFailureIsReportedNotThrown) {
  const auto dir = freshAuditDir("fail");
  ASSERT_TRUE(writeFileAtomic(dir / "not-a-dir", "x").ok());
  ManualClock clock(kNsPerSec);
  AuditLog log({dir / "not-a-dir" / "audit.jsonl"}, clock);
  EXPECT_FALSE(log.lastError().empty());
  const auto st = log.write("command", {{"command", "reset"}}, true);
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(log.failures(), 1u);
  EXPECT_NE(log.lastError().find("audit.jsonl"), std::string::npos) << log.lastError();
  std::filesystem::remove_all(dir);
}

TEST(AuditLog, AcceptedChangesStayInTheChangesFileWhateverIsRefused) {
  const auto dir = freshAuditDir("changes");
  ManualClock clock(kNsPerSec);
  AuditOptions o;
  o.file = dir / "audit.jsonl";
  o.maxBytes = 4096;
  o.keep = 1;
  AuditLog log(o, clock);
  EXPECT_EQ(log.changesFile(), dir / "audit.changes.jsonl");
  ASSERT_TRUE(log.writeChange("command", {{"command", "set_target"}, {"request_id", 1}, {"reply", "REPLY_CODE_OK"}}).ok());
  // Refusals from many sources (each one's first entry is written) rotate the log...
  for (int i = 0; i < 500; ++i)
    ASSERT_TRUE(log.write("command", {{"command", "reset"}, {"key_id", "k" + std::to_string(i)}, {"peer", "10.0.0.1"},
                                      {"reply", "REPLY_CODE_PRECONDITION_FAILED"}, {"pad", std::string(60, 'p')}},
                          false)
                    .ok());
  bool inLog = false;
  for (const char* f : {"audit.jsonl", "audit.jsonl.1"})
    for (const auto& j : lines(dir / f)) inLog = inLog || j.value("request_id", 0) == 1;
  EXPECT_FALSE(inLog) << "the refusals were meant to rotate the accepted entry out of the main log";
  // ...but not the changes file, which holds the accepted command, and only it.
  const auto changes = lines(dir / "audit.changes.jsonl");
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0]["command"], "set_target");
  EXPECT_FALSE(std::filesystem::exists(dir / "audit.changes.jsonl.1"));
  std::filesystem::remove_all(dir);
}

TEST(AuditLog, RefusalsAreCountedPerKeyAndPeerAndTheCountIsWritten) {
  const auto dir = freshAuditDir("per-key");
  ManualClock clock(kNsPerSec);
  AuditOptions o;
  o.file = dir / "audit.jsonl";
  o.burstPerKind = 5;
  o.maxSources = 2;
  {
    AuditLog log(o, clock);
    for (int i = 0; i < 30; ++i) ASSERT_TRUE(log.write("command", {{"key_id", "web"}, {"peer", "127.0.0.1"}}, false).ok());
    // Same key from another address, and another key: their own budgets.
    ASSERT_TRUE(log.write("command", {{"key_id", "web"}, {"peer", "10.0.0.7"}}, false).ok());
    ASSERT_TRUE(log.write("command", {{"key_id", "or-console"}, {"peer", "127.0.0.1"}}, false).ok());
    EXPECT_EQ(log.suppressed(), 25u);
    // Three sources in a table of two: "web@127.0.0.1" (25 pending) was forgotten, with an entry saying so.
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(log.write("command", {{"key_id", "or-console"}, {"peer", "127.0.0.1"}}, false).ok());
    // Destroyed with 6 suppressed from "or-console@127.0.0.1" pending: written at shutdown.
  }
  const auto l = lines(o.file);
  int web = 0, forgotten = 0, atExit = 0;
  for (const auto& j : l) {
    if (j["kind"] == "command" && j.value("key_id", "") == "web" && j.value("peer", "") == "127.0.0.1") ++web;
    if (j["kind"] == "audit_suppressed" && j["source"] == "command|web@127.0.0.1" && j["count"] == 25) ++forgotten;
    if (j["kind"] == "audit_suppressed" && j["source"] == "command|or-console@127.0.0.1" && j["count"] == 6) ++atExit;
  }
  EXPECT_EQ(web, 5);
  EXPECT_EQ(forgotten, 1);
  EXPECT_EQ(atExit, 1);
  std::filesystem::remove_all(dir);
}

// Adversarial review (issue 11): security events are rate limited per kind
// only, so whoever floods one kind decides which of its events are kept. A
// decoy peer sending junk handshakes (a new key each time, so the ZAP
// handler's per-key limit never holds them back) exhausts the refused_key
// burst; the rogue device's own refusal that follows is only counted.
TEST(AdversaryAuditLog, AFloodOfRefusalsFromOnePeerCannotHideAnotherPeersRefusal) {
  const auto dir = freshAuditDir("adv-flood");
  ManualClock clock(5 * kNsPerSec);
  const auto file = dir / "audit" / "audit.jsonl";
  {
    AuditLog log({file}, clock);
    for (int i = 0; i < 100; ++i) {
      ASSERT_TRUE(log.write("refused_key", {{"peer", "10.0.0.9"}, {"key", "junk-" + std::to_string(i)}}, false).ok());
      clock.advance(kNsPerMs);
    }
    ASSERT_TRUE(log.write("refused_key", {{"peer", "10.0.0.66"}, {"key", "rogue-tracker"}}, false).ok());
  }
  bool rogue = false;
  for (const auto& j : lines(file)) rogue = rogue || (j.contains("peer") && j["peer"] == "10.0.0.66");
  EXPECT_TRUE(rogue) << "the rogue peer's refusal is not in the audit log, only counted in a later suppressed_before";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace paonav::daemon
