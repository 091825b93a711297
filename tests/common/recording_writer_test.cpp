// The recording writer: what it appends is in the file in order, rotation
// gives each file its own header, old files are pruned, and a directory it
// cannot write is a reported problem, never a blocked or failed append.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <vector>

#include "paonav/common/recording_format.h"
#include "paonav/common/recording_writer.h"

namespace paonav {
namespace {

std::filesystem::path freshDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("paonav-rec-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d;
}

std::vector<std::filesystem::path> recFiles(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".rec") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

v1::RecordEnvelope imu(int i, size_t bytes = 100) {
  v1::RecordEnvelope e;
  e.set_kind(v1::RECORD_KIND_INPUT);
  e.set_source("marker");
  e.set_topic("imu");
  e.set_receive_time_ns(i * 10'000'000LL);
  e.set_payload(std::string(bytes, static_cast<char>(i)));
  return e;
}

TEST(RecordingWriter, WritesEveryRecordInOrderWithTheHeader) {
  const auto dir = freshDir("order");
  v1::RecordingHeader h;
  h.set_config_toml("x = 1\n");
  {
    RecordingWriter w({dir}, h);
    for (int i = 0; i < 500; ++i) {
      auto e = imu(i);
      w.append(e);
      EXPECT_EQ(e.sequence(), static_cast<uint64_t>(i + 1));
    }
    w.flush();
    EXPECT_EQ(w.counters().written, 500u);
    EXPECT_GE(w.counters().fsyncs, 1u);
    EXPECT_TRUE(w.problem().empty()) << w.problem();
  }
  const auto files = recFiles(dir);
  ASSERT_EQ(files.size(), 1u);
  auto r = RecordingReader::fromFile(files[0].string());
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->header().config_toml(), "x = 1\n");
  EXPECT_EQ(r->header().format(), kRecordingFormat);
  EXPECT_EQ(r->header().first_sequence(), 1u);
  v1::RecordEnvelope e;
  for (int i = 0; i < 500; ++i) {
    ASSERT_TRUE(r->next(&e));
    EXPECT_EQ(e.receive_time_ns(), i * 10'000'000LL);
  }
  EXPECT_FALSE(r->next(&e));
  std::filesystem::remove_all(dir);
}

TEST(RecordingWriter, RotatesBySizeAndKeepsTheNewestFiles) {
  const auto dir = freshDir("rotate");
  RecordingOptions o;
  o.directory = dir;
  o.maxBytes = 20'000;
  o.keep = 3;
  v1::RecordingHeader h;
  uint64_t id = 0;
  {
    RecordingWriter w(o, h);
    id = w.recordingId();
    for (int i = 0; i < 600; ++i) {
      auto e = imu(i, 200);
      w.append(e);
    }
    w.flush();
    EXPECT_GE(w.counters().files, 5u);
  }
  const auto files = recFiles(dir);
  ASSERT_EQ(files.size(), 3u);
  uint64_t expectFirst = 0;
  uint32_t lastSegment = 0;
  for (const auto& f : files) {
    EXPECT_LE(std::filesystem::file_size(f), o.maxBytes);
    auto r = RecordingReader::fromFile(f.string());
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->header().recording_id(), id);
    if (expectFirst) {
      EXPECT_EQ(r->header().first_sequence(), expectFirst);
      EXPECT_EQ(r->header().segment(), lastSegment + 1);
    }
    v1::RecordEnvelope e;
    uint64_t last = 0;
    while (r->next(&e)) last = e.sequence();
    EXPECT_EQ(r->stats().badRecords, 0u);
    expectFirst = last + 1;
    lastSegment = r->header().segment();
  }
  EXPECT_EQ(expectFirst, 601u);  // the newest file ends with the last record
  std::filesystem::remove_all(dir);
}

// Waits (up to 10 s, a loaded machine) until the writer's counters satisfy `done`.
template <typename Pred>
RecordingCounters waitFor(const RecordingWriter& w, Pred done) {
  const TimeNs end = MonotonicClock::instance().now() + 10 * kNsPerSec;
  RecordingCounters c = w.counters();
  while (!done(c) && MonotonicClock::instance().now() < end) {
    MonotonicClock::instance().sleepUntil(MonotonicClock::instance().now() + kNsPerMs);
    c = w.counters();
  }
  return c;
}

TEST(RecordingWriter, FsyncsOnItsOwnOncePerIntervalNotPerRecord) {
  const auto dir = freshDir("fsync");
  {
    // A long interval: the records are written at once, synced once (the
    // file's start), not again before the interval ends.
    RecordingOptions o;
    o.directory = dir / "long";
    o.fsyncIntervalMs = 60'000;
    RecordingWriter w(o, {});
    for (int i = 0; i < 20; ++i) {
      auto e = imu(i);
      w.append(e);
      const auto now = waitFor(w, [&](const RecordingCounters& c) { return c.written == static_cast<uint64_t>(i + 1); });
      ASSERT_EQ(now.written, static_cast<uint64_t>(i + 1)) << "written without a flush";
    }
    EXPECT_EQ(waitFor(w, [](const RecordingCounters& c) { return c.fsyncs >= 1; }).fsyncs, 1u);
  }
  {
    // A short one: what was written is synced without anyone asking.
    RecordingOptions o;
    o.directory = dir / "short";
    o.fsyncIntervalMs = 20;
    RecordingWriter w(o, {});
    auto e = imu(0);
    w.append(e);
    ASSERT_GE(waitFor(w, [](const RecordingCounters& c) { return c.fsyncs >= 1; }).fsyncs, 1u);
    e = imu(1);
    w.append(e);
    EXPECT_GE(waitFor(w, [](const RecordingCounters& c) { return c.fsyncs >= 2; }).fsyncs, 2u)
        << "the second record was never synced: the interval does not bound the loss at a power cut";
  }
  std::filesystem::remove_all(dir);
}

TEST(RecordingWriter, AnUnwritableDirectoryIsAProblemNotAStop) {
  const auto base = freshDir("unwritable");
  std::filesystem::create_directories(base);
  std::ofstream(base / "file") << "a file where the directory should be";
  RecordingOptions o;
  o.directory = base / "file" / "recordings";
  RecordingWriter w(o, {});
  for (int i = 0; i < 100; ++i) {
    auto e = imu(i);
    w.append(e);
  }
  w.flush();
  EXPECT_EQ(w.counters().records, 100u);
  EXPECT_EQ(w.counters().written, 0u);
  EXPECT_EQ(w.counters().dropped, 100u);
  EXPECT_NE(w.problem().find((base / "file" / "recordings").string()), std::string::npos) << w.problem();
  EXPECT_NE(w.problem().find("Not a directory"), std::string::npos) << w.problem();
  std::filesystem::remove_all(base);
}

// A full disk, as the process sees one: the file size limit (RLIMIT_FSIZE)
// makes write() fail with EFBIG part way through a record, as ENOSPC would.
TEST(RecordingWriter, AFullDiskLosesTheRecordsAfterItNotTheOnesBefore) {
  const auto dir = freshDir("full");
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto oldSignal = std::signal(SIGXFSZ, SIG_IGN);
  RecordingCounters c;
  std::string problem;
  {
    RecordingOptions o;
    o.directory = dir;
    RecordingWriter w(o, {});
    const rlimit small{30'000, old.rlim_max};
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
    for (int i = 0; i < 400; ++i) {
      auto e = imu(i, 200);
      w.append(e);
    }
    w.flush();
    c = w.counters();
    problem = w.problem();
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old), 0);
  }
  std::signal(SIGXFSZ, oldSignal);
  EXPECT_EQ(c.records, 400u);
  EXPECT_GT(c.written, 50u);
  EXPECT_GT(c.dropped, 0u);
  EXPECT_EQ(c.written + c.dropped, 400u) << "every record is either in the file or counted as lost";
  EXPECT_NE(problem.find("writing " + dir.string()), std::string::npos) << problem;
  EXPECT_NE(problem.find("File too large"), std::string::npos) << problem;

  const auto files = recFiles(dir);
  ASSERT_EQ(files.size(), 1u) << "no new file within the retry interval";
  auto r = RecordingReader::fromFile(files[0].string());
  ASSERT_TRUE(r.ok());
  v1::RecordEnvelope e;
  uint64_t n = 0;
  while (r->next(&e)) EXPECT_EQ(e.sequence(), ++n);
  EXPECT_EQ(n, c.written) << "every record written before the disk filled reads back, in order";
  EXPECT_EQ(r->stats().badRecords, 0u);
  EXPECT_EQ(r->stats().bytes + r->stats().tornTailBytes, std::filesystem::file_size(files[0]))
      << "the record the disk cut is a torn tail, nothing else";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace paonav
