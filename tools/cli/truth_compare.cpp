#include "truth_compare.h"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace paonav::cli {

void ErrorStats::add(double e) {
  const double a = std::abs(e);
  ++samples;
  sumAbs += a;
  sumSq += e * e;
  if (a > maxAbs) maxAbs = a;
}

double ErrorStats::rms() const { return samples ? std::sqrt(sumSq / static_cast<double>(samples)) : 0.0; }

std::string modeText(v1::NavMode mode) {
  std::string n = v1::NavMode_Name(mode);
  const std::string prefix = "NAV_MODE_";
  if (n.rfind(prefix, 0) == 0) n = n.substr(prefix.size());
  return n;
}

Result<TruthCompare> TruthCompare::create(const std::string& spec, TimeNs simEpoch) {
  std::string file;
  if (spec == "sim") file = "";
  else if (spec.rfind("sim:", 0) == 0) file = spec.substr(4);
  else return Error(ErrorCode::kInvalidArgument, "--truth must be sim or sim:FILE, not \"" + spec + "\"");
  if (simEpoch <= 0) return Error(ErrorCode::kInvalidArgument, "--truth needs --sim-epoch NS (the devices' shared epoch)");
  PAONAV_ASSIGN_OR_RETURN(Scenario s, Scenario::load(file));
  return TruthCompare(std::move(s), simEpoch);
}

TruthSample TruthCompare::add(const v1::NavState& nav) {
  const TimeNs t = nav.header().capture_time_ns();
  const TimeNs ts = t - epoch_;
  TruthSample out;
  out.scenarioS = nsToSec(ts);
  if (const Phase* p = scenario_.phaseAt(ts)) out.phase = p->name;
  out.radiographic = scenario_.acetabularOrientation(ts).radiographic;
  ++messages_;
  if (lastT_ >= 0 && t > lastT_) {
    const double dt = nsToSec(t - lastT_);
    modeSeconds_[lastMode_] += dt;
    if (lastLive_) liveSeconds_ += dt;
  }
  lastT_ = t;
  lastMode_ = modeText(nav.mode());
  lastLive_ = nav.live();
  if (nav.live()) {
    ri_.add(nav.current().radiographic().inclination_deg() - out.radiographic.inclinationDeg);
    ra_.add(nav.current().radiographic().anteversion_deg() - out.radiographic.anteversionDeg);
  }
  return out;
}

std::string TruthCompare::summaryText() const {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2);
  o << "summary against ground truth (" << messages_ << " nav states, live " << liveSeconds_ << " s)\n";
  o << "  radiographic inclination  mean |err| " << ri_.meanAbs() << " deg  max " << ri_.maxAbs << " deg  rms "
    << ri_.rms() << " deg\n";
  o << "  radiographic anteversion  mean |err| " << ra_.meanAbs() << " deg  max " << ra_.maxAbs << " deg  rms "
    << ra_.rms() << " deg\n";
  o << "  time in each mode:";
  for (const auto& [mode, s] : modeSeconds_) o << "  " << mode << " " << s << " s";
  o << "\n";
  return o.str();
}

std::string TruthCompare::summaryJson() const {
  std::ostringstream o;
  o << std::setprecision(6);
  auto stats = [&](const ErrorStats& e) {
    std::ostringstream s;
    s << std::setprecision(6) << "{\"samples\":" << e.samples << ",\"mean_abs_deg\":" << e.meanAbs()
      << ",\"max_abs_deg\":" << e.maxAbs << ",\"rms_deg\":" << e.rms() << "}";
    return s.str();
  };
  o << "{\"summary\":{\"messages\":" << messages_ << ",\"live_s\":" << liveSeconds_
    << ",\"radiographic_inclination\":" << stats(ri_) << ",\"radiographic_anteversion\":" << stats(ra_)
    << ",\"mode_seconds\":{";
  bool first = true;
  for (const auto& [mode, s] : modeSeconds_) {
    o << (first ? "" : ",") << "\"" << mode << "\":" << s;
    first = false;
  }
  o << "}}}";
  return o.str();
}

}  // namespace paonav::cli
