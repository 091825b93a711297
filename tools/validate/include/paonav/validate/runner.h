#pragma once
// Runs one study case through the host core exactly as paonavd would, but
// faster than real time and without sockets: the simulated camera renders
// every frame (paonav::tracker_sim), the scenario gives every IMU sample, and
// one host Pipeline per fusion mode consumes the same inputs. The workflow
// steps are the daemon's: collect calibration pairs during the calibration
// phase and solve, register the APP from the still registration window, take
// the t0 reference during attach, then measure at every held reorientation.

#include <functional>
#include <string>
#include <vector>

#include "paonav/common/result.h"
#include "paonav/host/fusion/orientation_filter.h"
#include "paonav/validate/study.h"

namespace paonav::validate {

struct RunOptions {
  int width = 1280;          // rendered frame size
  int height = 720;
  double fps = 30.0;         // camera rate (the IMU runs at the scenario's rate)
  // Called now and then with the case's progress, 0..1.
  std::function<void(double)> progress;
};

// One held reorientation, one fusion mode.
struct Measurement {
  std::string caseName;
  int caseIndex = 0;
  int reorientation = 0;     // 1..N
  std::string mode;          // "mekf", "paper", "marker-only", "imu-only"
  AnglePair truth;           // scenario ground truth, radiographic, degrees
  AnglePair reference;       // truth + reference-tracker noise (what the paper compared with)
  AnglePair measured;        // paonav's output
  bool valid = false;        // the mode had an estimate
  bool optical = false;      // the marker was being seen at the measurement
  // The estimate's R_C_A against the true one, and the 1 sigma the filter
  // claims for it (its covariance's largest axis): (error / sigma)^2 is a
  // lower bound of the attitude NEES at the measurement.
  double filterErrorDeg = 0.0;
  double filterSigmaDeg = 0.0;
  double errorInclinationDeg() const { return measured.inclinationDeg - reference.inclinationDeg; }
  double errorAnteversionDeg() const { return measured.anteversionDeg - reference.anteversionDeg; }
};

struct CaseResult {
  std::string caseName;
  double calibrationErrorDeg = 0.0;   // recovered R_A_I vs the scenario's, degrees
  double calibrationResidualDeg = 0.0;
  int calibrationPairs = 0;
  double registrationErrorDeg = 0.0;  // recovered R_R_P vs truth, degrees
  double framesPerSecond = 0.0;       // simulation speed: frames processed per wall second
  std::vector<Measurement> measurements;
};

// The filter options a study mode runs with. The paper modes run the
// published filter as printed: no innovation gate and no re-initialisation.
host::FusionOptions fusionOptionsForMode(const ModeSpec& mode);

// What the reference tracker reports at tm for the tracking started at t0:
// the true fragment rotation seen in its own (mis-registered) APP frame,
// with its bodies' error at both ends, applied to the true native axis.
AnglePair referenceAngles(const Scenario& sc, const CaseErrors& errors, double noiseDeg, TimeNs t0, TimeNs tm,
                          uint64_t seed, uint64_t index);

// Errors: the case's scenario cannot be built, calibration or registration
// fails (the message says which and why), or the marker is never found at t0.
Result<CaseResult> runCase(const Study& study, size_t caseIndex, const RunOptions& options = {});

}  // namespace paonav::validate
