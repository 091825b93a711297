// hil: the session recording of a loopback run. paonavd is killed (-9) in
// the middle of tracking: its recording reads to its last whole record and
// replays (the same host core, no sockets) to the very nav states it had
// published. Started again, it resumes tracking from its state files; that
// second recording starts from the state its header names and replays
// identically too.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <map>

#include "hil_checks.h"
#include "recording_set.h"
#include "replay.h"

namespace paonav::hil {
namespace {

const std::string kScenario = [] {
  ShortWorkflow w;
  w.name = "hil-recording";
  w.seed = 11;
  w.calibrationPoses = 8;
  w.reorientations = 4;
  w.reorientHoldS = 1.5;
  return scenarioToml(w);
}();

struct ReadBack {
  RecordingReadStats stats;
  std::map<v1::RecordKind, uint64_t> kinds;
  uint64_t fileBytes = 0;
  v1::RecordingHeader header;
};

ReadBack readBack(const std::filesystem::path& file) {
  ReadBack out;
  auto set = record::RecordingSet::open(file);
  EXPECT_TRUE(set.ok()) << set.error().message;
  if (!set.ok()) return out;
  out.header = set->header();
  v1::RecordEnvelope e;
  while (set->next(&e).valueOr(false)) ++out.kinds[e.kind()];
  out.stats = set->stats();
  for (const auto& f : set->files()) out.fileBytes += std::filesystem::file_size(f.path);
  return out;
}

void expectIdenticalReplay(const std::filesystem::path& file, const std::string& what, bool expectTracking) {
  record::ReplayOptions o;
  o.recording = file.string();
  uint64_t trackingStates = 0;
  o.onNav = [&](const v1::NavState& n) {
    if (n.mode() == v1::NAV_MODE_TRACKING_OPTICAL || n.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY) ++trackingStates;
  };
  auto r = record::runReplay(o);
  ASSERT_TRUE(r.ok()) << r.error().describe();
  report("recording", what + ": " + record::describe(*r));
  EXPECT_TRUE(r->identicalRun()) << record::describe(*r);
  EXPECT_EQ(r->identical, r->recordedNav);
  EXPECT_EQ(r->modeMismatches, 0u);
  EXPECT_LE(r->maxAngleDiffDeg, 1e-9);
  EXPECT_GT(r->recordedNav, 200u);
  if (expectTracking) EXPECT_GT(trackingStates, 100u) << "the replay never tracked";
}

TEST(HilRecording, KilledDaemonsRecordingReadsToItsLastRecordAndBothRunsReplayIdentically) {
  auto sys = LoopbackSystem::startTracking("recording", kScenario);
  ASSERT_TRUE(sys.ok()) << sys.error().describe();
  LoopbackSystem& s = **sys;
  const std::filesystem::path dir = s.workDir() + "/state/recordings";
  s.sleepUntilScenario(s.phaseEndS("reorient-2"));
  s.daemon().signal(SIGKILL);
  ASSERT_TRUE(s.daemon().wait(std::chrono::seconds(5)).has_value());
  // Started again at once: it restores calibration, registration and t0 and tracks on.
  ASSERT_TRUE(s.restartDaemon().ok());
  const TimeNs restarted = MonotonicClock::instance().now();

  auto files = record::listRecordingFiles(dir);
  ASSERT_TRUE(files.ok()) << files.error().message;
  ASSERT_GE(files->size(), 1u);
  const auto first = files->front().path;
  const ReadBack rb = readBack(first);
  report("recording", "after kill -9: " + std::to_string(rb.stats.records) + " records, " +
                          std::to_string(rb.stats.bytes) + " of " + std::to_string(rb.fileBytes) + " bytes whole, torn tail " +
                          std::to_string(rb.stats.tornTailBytes));
  // Every byte is a whole record but for the torn tail of the last write.
  EXPECT_EQ(rb.stats.bytes + rb.stats.tornTailBytes, rb.fileBytes);
  EXPECT_EQ(rb.stats.badRecords, 0u);
  EXPECT_EQ(rb.stats.duplicates, 0u);
  EXPECT_EQ(rb.stats.sequenceGaps, 0u);
  EXPECT_GE(rb.kinds.at(v1::RECORD_KIND_COMMAND), 3u);  // calibrate, register, track at least
  EXPECT_GT(rb.kinds.at(v1::RECORD_KIND_CLOCK_PROBE), 10u);
  EXPECT_GT(rb.kinds.at(v1::RECORD_KIND_INPUT), 1000u);
  EXPECT_FALSE(rb.header.has_tracking()) << "the first run started without a t0";

  MonotonicClock::instance().sleepUntil(restarted + 5 * kNsPerSec);
  (void)s.daemon().stop();
  files = record::listRecordingFiles(dir);
  ASSERT_TRUE(files.ok());
  ASSERT_EQ(files->size(), 2u);
  const auto second = files->back().path;
  const ReadBack rb2 = readBack(second);
  EXPECT_TRUE(rb2.header.has_calibration() && rb2.header.has_registration() && rb2.header.has_tracking())
      << "the restarted daemon's header names the state it restored";
  EXPECT_EQ(rb2.stats.bytes, rb2.fileBytes) << "a clean stop leaves no torn tail";
  EXPECT_EQ(rb2.stats.badRecords, 0u);
  // The replays after both runs: they take a while on a loaded machine.
  expectIdenticalReplay(first, "run killed while tracking", true);
  expectIdenticalReplay(second, "restarted run, stopped cleanly", true);
}

}  // namespace
}  // namespace paonav::hil
