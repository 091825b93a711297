#include "replay.h"

#include <google/protobuf/util/message_differencer.h>
#include <unistd.h>

#include <toml++/toml.h>

#include <cmath>
#include <deque>
#include <fstream>
#include <sstream>

#include "paonav/common/config.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/daemon.h"
#include "recording_set.h"

namespace paonav::record {
namespace {

// "section.key=value" into the document, the value read as TOML.
Status applySetting(TomlDocument& doc, const std::string& setting) {
  const auto eq = setting.find('=');
  if (eq == std::string::npos || eq == 0)
    return Error(ErrorCode::kInvalidArgument, "--set " + setting + ": expected SECTION.KEY=VALUE, e.g. fusion.filter=paper");
  const std::string key = setting.substr(0, eq), value = setting.substr(eq + 1);
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value);
  } catch (const toml::parse_error&) {
    try {
      // A bare word is meant as a string: fusion.filter=paper.
      parsed = toml::parse("v = \"" + value + "\"");
    } catch (const toml::parse_error& e) {
      return Error(ErrorCode::kInvalidArgument, "--set " + setting + ": the value is not TOML: " + std::string(e.description()));
    }
  }
  toml::table* t = doc.table.get();
  std::string rest = key;
  for (auto dot = rest.find('.'); dot != std::string::npos; dot = rest.find('.')) {
    const std::string part = rest.substr(0, dot);
    rest = rest.substr(dot + 1);
    if (!t->contains(part)) t->insert(part, toml::table{});
    t = (*t)[part].as_table();
    if (!t) return Error(ErrorCode::kInvalidArgument, "--set " + setting + ": " + part + " is not a table");
  }
  t->insert_or_assign(rest, *parsed.get("v"));
  return okStatus();
}

v1::NavState comparable(v1::NavState n) {
  n.mutable_header()->clear_publish_time_ns();
  n.mutable_latency()->clear_frame_processing_ms();
  return n;
}

bool tracking(const v1::NavState& n) {
  return n.mode() == v1::NAV_MODE_TRACKING_OPTICAL || n.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY;
}

double maxAngleDiff(const v1::NavState& a, const v1::NavState& b) {
  auto d = [](const v1::AcetabularAngles& x, const v1::AcetabularAngles& y) {
    return std::max(std::abs(x.inclination_deg() - y.inclination_deg()), std::abs(x.anteversion_deg() - y.anteversion_deg()));
  };
  return std::max({d(a.current().radiographic(), b.current().radiographic()), d(a.current().operative(), b.current().operative()),
                   d(a.current().anatomic(), b.current().anatomic()), d(a.delta_radiographic(), b.delta_radiographic())});
}

std::string describeState(const v1::NavState& n) {
  std::ostringstream o;
  o.precision(12);
  o << v1::NavMode_Name(n.mode()) << (n.live() ? " live" : " not live") << ", RI " << n.current().radiographic().inclination_deg()
    << " RA " << n.current().radiographic().anteversion_deg();
  if (!n.reason().empty()) o << " (" << n.reason() << ")";
  return o.str();
}

class Comparator {
 public:
  explicit Comparator(ReplayResult* r) : r_(r) {}
  void replayed(const v1::NavState& n) {
    ++r_->replayedNav;
    replayed_.push_back(n);
  }
  void recorded(const std::string& payload, TimeNs t) {
    ++r_->recordedNav;
    v1::NavState rec;
    if (!rec.ParseFromString(payload)) {
      note("nav record at " + std::to_string(t) + " ns does not parse");
      return;
    }
    if (replayed_.empty()) {
      note("recorded nav state " + std::to_string(r_->recordedNav) + " (" + describeState(rec) + ") was not replayed");
      return;
    }
    const v1::NavState rep = std::move(replayed_.front());
    replayed_.pop_front();
    std::string diff;
    google::protobuf::util::MessageDifferencer d;
    d.ReportDifferencesToString(&diff);
    if (d.Compare(comparable(rec), comparable(rep))) {
      ++r_->identical;
    } else {
      if (diff.size() > 400) diff = diff.substr(0, 400) + "...";
      note("nav state " + std::to_string(r_->recordedNav) + " (recorded " + describeState(rec) + "; replayed " +
           describeState(rep) + "):\n" + diff);
    }
    if (rec.mode() != rep.mode() || rec.live() != rep.live()) ++r_->modeMismatches;
    r_->maxAngleDiffDeg = std::max(r_->maxAngleDiffDeg, maxAngleDiff(rec, rep));
    if (tracking(rec) && tracking(rep)) {
      const auto& a = rec.current().radiographic();
      const auto& b = rep.current().radiographic();
      sumSq_ += std::pow(a.inclination_deg() - b.inclination_deg(), 2) + std::pow(a.anteversion_deg() - b.anteversion_deg(), 2);
      ++r_->comparedTracking;
    }
  }
  void finish() {
    if (r_->comparedTracking) r_->rmsRadiographicDiffDeg = std::sqrt(sumSq_ / (2.0 * static_cast<double>(r_->comparedTracking)));
  }

 private:
  void note(const std::string& s) {
    if (r_->firstDifference.empty()) r_->firstDifference = s;
  }
  ReplayResult* r_;
  std::deque<v1::NavState> replayed_;
  double sumSq_ = 0.0;
};

Result<std::filesystem::path> scratchDir(const std::string& wanted) {
  std::filesystem::path d = wanted.empty() ? std::filesystem::temp_directory_path() /
                                                 ("paonav-replay-" + std::to_string(::getpid()))
                                           : std::filesystem::path(wanted);
  std::error_code ec;
  std::filesystem::remove_all(d / "state", ec);
  std::filesystem::create_directories(d / "state", ec);
  if (ec) return Error(ErrorCode::kIo, "creating " + (d / "state").string() + ": " + ec.message());
  return d;
}

}  // namespace

Result<ReplayResult> runReplay(const ReplayOptions& options) {
  PAONAV_ASSIGN_OR_RETURN(RecordingSet set, RecordingSet::open(options.recording));
  const v1::RecordingHeader& h = set.header();
  if (h.config_toml().empty() || h.intrinsics_yaml().empty())
    return Error(ErrorCode::kCorrupt, options.recording + ": the header names no configuration or no intrinsics: cannot replay");
  PAONAV_ASSIGN_OR_RETURN(TomlDocument doc, parseToml(h.config_toml(), "<recorded configuration>"));
  for (const auto& s : options.set) PAONAV_TRY(applySetting(doc, s));
  auto parsed = daemon::readDaemonConfig(doc);
  if (!parsed.ok()) return parsed.error().wrap("recorded configuration with --set");
  daemon::DaemonConfig cfg = *parsed;
  PAONAV_ASSIGN_OR_RETURN(std::filesystem::path work, scratchDir(options.workDir));
  // A scratch directory of our own making goes when the replay ends; one the caller named stays.
  struct Cleanup {
    std::filesystem::path dir;
    ~Cleanup() {
      std::error_code ec;
      if (!dir.empty()) std::filesystem::remove_all(dir, ec);
    }
  } cleanup{options.workDir.empty() ? work : std::filesystem::path()};
  cfg.stateDir = work / "state";
  cfg.auditFile = work / "audit.jsonl";
  cfg.intrinsicsFile = work / "camera.yaml";
  std::ofstream(cfg.intrinsicsFile, std::ios::binary) << h.intrinsics_yaml();

  ReplayResult result;
  result.configChanged = !options.set.empty();
  Comparator cmp(&result);
  std::deque<v1::CommandReply> replies;
  daemon::ReplayObserver obs;
  obs.nav = [&](const v1::NavState& n) {
    cmp.replayed(n);
    if (options.onNav) options.onNav(n);
  };
  obs.reply = [&](const v1::CommandReply& r) { replies.push_back(r); };
  ManualClock clock(h.start_time_ns());
  PAONAV_ASSIGN_OR_RETURN(auto d, daemon::Daemon::createReplay(cfg, h, clock, obs));

  const auto& real = MonotonicClock::instance();
  const TimeNs realStart = real.now();
  TimeNs first = -1, last = -1;
  v1::RecordEnvelope e;
  for (;;) {
    PAONAV_ASSIGN_OR_RETURN(bool more, set.next(&e));
    if (!more) break;
    ++result.records;
    const TimeNs t = e.receive_time_ns();
    if (first < 0) first = t;
    last = std::max(last, t);
    if (options.realtime) real.sleepUntil(realStart + (t - first));
    clock.set(t);
    if (e.kind() == v1::RECORD_KIND_NAV) {
      cmp.recorded(e.payload(), t);
    } else if (e.kind() == v1::RECORD_KIND_COMMAND_REPLY) {
      v1::CommandReply rec;
      if (!rec.ParseFromString(e.payload()) || replies.empty() || replies.front().code() != rec.code()) ++result.replyMismatches;
      if (!replies.empty()) replies.pop_front();
    } else {
      d->feed(e);
    }
  }
  cmp.finish();
  result.readSummary = set.summary();
  result.seconds = first < 0 ? 0.0 : nsToSec(last - first);
  return result;
}

std::string describe(const ReplayResult& r) {
  std::ostringstream o;
  o.precision(3);
  o << "read: " << r.readSummary << "\n";
  o << "recorded span " << r.seconds << " s; nav states recorded " << r.recordedNav << ", replayed " << r.replayedNav
    << ", identical " << r.identical;
  if (r.replayedNav > r.recordedNav) o << " (" << r.replayedNav - r.recordedNav << " replayed after the recording's last nav state)";
  o << "\n";
  o << "mode or live differs in " << r.modeMismatches << "; largest angle difference " << r.maxAngleDiffDeg << " deg";
  if (r.comparedTracking) o << "; RMS radiographic difference " << r.rmsRadiographicDiffDeg << " deg over " << r.comparedTracking << " tracking states";
  o << "\n";
  if (r.replyMismatches) o << "command replies with another code: " << r.replyMismatches << "\n";
  if (!r.firstDifference.empty()) o << "first difference: " << r.firstDifference << "\n";
  if (!r.configChanged) o << (r.identicalRun() ? "IDENTICAL: the replay reproduced every recorded nav state\n"
                                               : "DIFFERENT: the replay did not reproduce the recording\n");
  return o.str();
}

}  // namespace paonav::record
