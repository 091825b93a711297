#include "render.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "paonav/common/escape.h"

namespace paonav::cli {
namespace {

std::string signedFixed(double v, int prec = 1) {
  std::ostringstream o;
  o << std::showpos << std::fixed << std::setprecision(prec) << v;
  return o.str();
}

// Text from paonavd (and through it from the devices) is printed escaped:
// a control byte in it could move the cursor and rewrite the line.
std::string safe(const std::string& text) { return escapeForLog(text, 2000); }

std::string link(const char* name, const v1::LinkStatus& l) {
  std::ostringstream o;
  o << name << (l.connected() ? " up" : " DOWN");
  if (l.last_message_age_ms() >= 0) o << " " << std::fixed << std::setprecision(0) << l.last_message_age_ms() << "ms";
  if (l.rejected()) o << " rej " << l.rejected();
  if (l.dropped()) o << " drop " << l.dropped();
  o << (l.encrypted() ? " (CURVE, key pinned)" : " (PLAINTEXT)");
  return o.str();
}

}  // namespace

std::string navLine(const v1::NavState& nav, const TruthSample* truth) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(1);
  o << std::left << std::setw(18) << modeText(nav.mode()) << std::right << (nav.live() ? " live " : " ---- ");
  const bool haveAngles = nav.has_current();
  if (haveAngles) {
    const auto& r = nav.current().radiographic();
    o << " RI " << std::setw(5) << r.inclination_deg() << " RA " << std::setw(5) << r.anteversion_deg() << " (d "
      << signedFixed(nav.delta_radiographic().inclination_deg()) << "/"
      << signedFixed(nav.delta_radiographic().anteversion_deg()) << ")";
  } else {
    o << " RI   --- RA   ---";
  }
  if (truth) {
    o << " | truth RI " << std::setw(5) << truth->radiographic.inclinationDeg << " RA " << std::setw(5)
      << truth->radiographic.anteversionDeg;
    if (haveAngles && nav.live())
      o << " err " << signedFixed(nav.current().radiographic().inclination_deg() - truth->radiographic.inclinationDeg, 2)
        << "/" << signedFixed(nav.current().radiographic().anteversion_deg() - truth->radiographic.anteversionDeg, 2);
    o << " [" << std::setprecision(1) << truth->scenarioS << "s " << truth->phase << "]";
  }
  if (nav.has_target()) {
    o << " target " << nav.target_radiographic().inclination_deg() << "/" << nav.target_radiographic().anteversion_deg();
  }
  o << std::setprecision(2) << "  q " << nav.quality().score() << std::setprecision(1) << " sd "
    << nav.quality().orientation_sigma_deg() << "deg";
  if (nav.time_since_optical_fix_s() >= 0) o << " fix " << std::setprecision(2) << nav.time_since_optical_fix_s() << "s";
  if (!nav.live() && !nav.reason().empty()) o << "  (" << safe(nav.reason()) << ")";
  return o.str();
}

std::string statusText(const v1::StatusReply& s, double clockWarnMs) {
  const auto& nav = s.nav();
  std::ostringstream o;
  o << std::fixed << std::setprecision(2);
  o << "paonavd " << safe(s.version()) << ", state in " << safe(s.state_dir()) << "\n";
  o << "mode:         " << modeText(nav.mode()) << (nav.live() ? " (live)" : " (not live)") << " - " << safe(nav.reason()) << "\n";
  o << "marker:       id " << safe(nav.marker_id()) << ", fusion " << safe(nav.fusion()) << "\n";
  o << "calibration:  ";
  if (s.calibrated())
    o << "yes, standard error " << s.calibration().standard_error_deg() << " deg, residual "
      << s.calibration().residual_deg() << " deg, " << s.calibration().pairs() << " pairs\n";
  else if (s.calibration_progress().collecting())
    o << "collecting: " << progressLine(s.calibration_progress()) << "\n";
  else
    o << "no\n";
  o << "registration: ";
  if (s.registered())
    o << "yes, " << s.registration().samples() << " samples over " << s.registration().window_s() << " s, motion "
      << s.registration().motion_deg() << " deg\n";
  else
    o << "no\n";
  o << "tracking:     ";
  if (s.tracking()) {
    const auto& t = s.tracking_reference();
    o << "yes, " << (t.side() == v1::HIP_SIDE_LEFT ? "left" : "right") << " hip, native RI "
      << t.reference().radiographic().inclination_deg() << " RA " << t.reference().radiographic().anteversion_deg()
      << (t.resumed() ? " (resumed from the state directory)" : "") << "\n";
    o << "angles:       " << navLine(nav) << "\n";
  } else {
    o << "no\n";
  }
  o << "links:        " << link("tracker", nav.tracker()) << ", " << link("marker", nav.marker()) << "\n";
  o << "clients:      nav " << (s.nav_encrypted() ? "CURVE (allow-list)" : "PLAINTEXT") << ", command "
    << (s.command_encrypted() ? "CURVE (allow-list, role command)" : "PLAINTEXT")
    << (s.client_key_id().empty() ? "" : ", you are \"" + safe(s.client_key_id()) + "\"") << "\n";
  o << "clocks:       " << clockText(nav.latency(), clockWarnMs) << "\n";
  return o.str();
}

std::string clockText(const v1::NavLatency& l, double clockWarnMs) {
  // Offsets are between the devices' CLOCK_MONOTONIC and the host's, so their
  // size only says when each machine booted; the uncertainty (half the best
  // probe round trip) is what limits frame/IMU alignment. chrony keeps the
  // clocks' rates together so the offset holds between probes.
  std::ostringstream o;
  o << std::fixed << std::setprecision(3);
  auto one = [&](const char* name, double offsetMs, double uncertaintyMs) {
    o << name << " ";
    if (uncertaintyMs <= 0) {
      o << "not measured";
      return;
    }
    o << std::showpos << offsetMs << std::noshowpos << " ms +/- " << uncertaintyMs << " ms";
    if (uncertaintyMs > clockWarnMs) o << " WARNING: above " << clockWarnMs << " ms";
  };
  one("tracker", l.tracker_clock_offset_ms(), l.tracker_clock_uncertainty_ms());
  o << ", ";
  one("marker", l.marker_clock_offset_ms(), l.marker_clock_uncertainty_ms());
  return o.str();
}

std::string progressLine(const v1::CalibrationProgress& p, int width) {
  const double want = std::max(1u, p.pairs_wanted());
  const double fPairs = std::min(1.0, p.pairs() / want);
  const double fSpread = p.axis_spread_wanted() > 0 ? std::min(1.0, p.axis_spread() / p.axis_spread_wanted()) : 1.0;
  const int filled = static_cast<int>(std::lround(std::min(fPairs, fSpread) * width));
  std::ostringstream o;
  o << "[" << std::string(static_cast<size_t>(filled), '#') << std::string(static_cast<size_t>(width - filled), '.') << "] "
    << std::setw(2) << p.pairs() << "/" << p.pairs_wanted() << " pairs  spread " << std::fixed << std::setprecision(2)
    << p.axis_spread() << "/" << p.axis_spread_wanted() << "  " << (p.marker_seen() ? "seen " : "---- ")
    << (p.marker_still() ? "still " : "----- ") << " " << safe(p.hint());
  return o.str();
}

}  // namespace paonav::cli
