#include "hil_checks.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace paonav::hil {

bool trackingLive(const v1::NavState& n) {
  return n.live() && (n.mode() == v1::NAV_MODE_TRACKING_OPTICAL || n.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY);
}

double scenarioSeconds(const LoopbackSystem& sys, const NavSample& s) {
  return nsToSec(s.nav.header().capture_time_ns() - sys.epoch());
}

HoldError holdError(const LoopbackSystem& sys, const std::vector<NavSample>& nav, const Phase& hold, double windowS) {
  HoldError e;
  e.index = hold.index;
  const double to = nsToSec(hold.end) - 0.1;
  const double from = to - windowS;
  const auto truth = sys.scenario().acetabularOrientation(secToNs(to));
  e.truthRI = truth.radiographic.inclinationDeg;
  e.truthRA = truth.radiographic.anteversionDeg;
  double sumI = 0, sumA = 0;
  for (const NavSample& s : nav) {
    const double t = scenarioSeconds(sys, s);
    if (t < from || t >= to) continue;
    if (!s.nav.live()) {
      ++e.notLive;
      continue;
    }
    sumI += s.nav.current().radiographic().inclination_deg();
    sumA += s.nav.current().radiographic().anteversion_deg();
    ++e.samples;
  }
  if (e.samples > 0) {
    e.measuredRI = sumI / e.samples;
    e.measuredRA = sumA / e.samples;
  }
  return e;
}

SpanError spanError(const LoopbackSystem& sys, const std::vector<NavSample>& nav, double fromS, double toS) {
  SpanError e;
  for (const NavSample& s : nav) {
    const double t = scenarioSeconds(sys, s);
    if (t < fromS || t >= toS) continue;
    ++e.samples;
    if (!s.nav.live()) continue;
    ++e.live;
    if (s.nav.mode() == v1::NAV_MODE_TRACKING_IMU_ONLY) ++e.imuOnly;
    if (s.nav.mode() == v1::NAV_MODE_TRACKING_OPTICAL) ++e.optical;
    const auto truth = truthAt(sys, s.nav);
    e.maxRI = std::max(e.maxRI, std::abs(s.nav.current().radiographic().inclination_deg() -
                                         truth.radiographic.inclinationDeg));
    e.maxRA = std::max(e.maxRA, std::abs(s.nav.current().radiographic().anteversion_deg() -
                                         truth.radiographic.anteversionDeg));
  }
  return e;
}

void report(const std::string& test, const std::string& figures) {
  std::printf("hil %s: %s\n", test.c_str(), figures.c_str());
  std::fflush(stdout);
}

}  // namespace paonav::hil
