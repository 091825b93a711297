#pragma once
// Shared measurements of the hil tests: angle errors of nav states against
// the scenario's truth, per held reorientation, and the figures printed.

#include <string>
#include <vector>

#include "paonav/testing/loopback_system.h"

namespace paonav::hil {

struct HoldError {
  int index = 0;
  double truthRI = 0, truthRA = 0;
  double measuredRI = 0, measuredRA = 0;  // mean over the window
  int samples = 0;
  int notLive = 0;
  double errRI() const { return measuredRI - truthRI; }
  double errRA() const { return measuredRA - truthRA; }
};

// Mean reported radiographic angles over the last `windowS` of a hold
// (ending 0.1 s before the hold ends), against the truth there.
HoldError holdError(const LoopbackSystem& sys, const std::vector<NavSample>& nav, const Phase& hold,
                    double windowS = 0.8);

// Largest |angle error| over the live nav states with capture time in [fromS, toS).
struct SpanError {
  double maxRI = 0, maxRA = 0;
  int samples = 0, live = 0;
  int imuOnly = 0, optical = 0;
};
SpanError spanError(const LoopbackSystem& sys, const std::vector<NavSample>& nav, double fromS, double toS);

// Live and tracking (optically or on the IMU alone).
bool trackingLive(const v1::NavState& n);

// Scenario time of a nav state, seconds.
double scenarioSeconds(const LoopbackSystem& sys, const NavSample& s);

// Prints one line "hil <test>: <figures>" for the reader of the log.
void report(const std::string& test, const std::string& figures);

}  // namespace paonav::hil
