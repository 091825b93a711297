#include "paonav/host/registration/app_registration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "paonav/host/fusion/orientation_filter.h"

namespace paonav::host {
namespace {

std::string fmt(const char* f, double a, double b = 0.0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

}  // namespace

Result<RegistrationResult> registerApp(std::span<const ImuMeasurement> all, const std::optional<Quat>& qAI,
                                       const RegistrationOptions& o) {
  if (!qAI) return Error(ErrorCode::kPrecondition, "registration needs the IMU-to-marker calibration first");
  PAONAV_TRY(validateQuat(*qAI, "calibration R_A_I"));
  if (all.empty()) return Error(ErrorCode::kPrecondition, "no IMU samples in the registration window");
  for (size_t i = 0; i < all.size(); ++i) {
    PAONAV_TRY(validateImuMeasurement(all[i]));
    if (i > 0 && all[i].t <= all[i - 1].t)
      return Error(ErrorCode::kInvalidArgument, "registration window samples are not in increasing time");
  }
  // The newest maxWindowS, cut at the last hole.
  const TimeNs tEnd = all.back().t;
  size_t first = all.size() - 1;
  while (first > 0 && tEnd - all[first - 1].t <= secToNs(o.maxWindowS) &&
         nsToSec(all[first].t - all[first - 1].t) <= o.maxGapS)
    --first;
  const std::span<const ImuMeasurement> w = all.subspan(first);
  const double spanS = nsToSec(w.back().t - w.front().t);
  if (spanS < o.minWindowS || static_cast<int>(w.size()) < o.minSamples)
    return Error(ErrorCode::kPrecondition,
                 fmt("IMU window of %.2f s is too short (need %.2f s of continuous samples): hold the device still longer",
                     spanS, o.minWindowS));
  int calGyro = 3, calAccel = 3;
  for (const ImuMeasurement& m : w) {
    calGyro = std::min(calGyro, m.calibGyro);
    calAccel = std::min(calAccel, m.calibAccel);
  }
  if (calGyro < o.minCalibGyro || calAccel < o.minCalibAccel)
    return Error(ErrorCode::kPrecondition,
                 fmt("IMU not calibrated enough (gyro %.0f, accel %.0f of 3): keep the marker still a few seconds and retry",
                     calGyro, calAccel));
  double maxAbsDot = 1.0;
  for (size_t i = 0; i < w.size(); ++i)
    for (size_t j = i + 1; j < w.size(); ++j) maxAbsDot = std::min(maxAbsDot, std::abs(w[i].qRI.dot(w[j].qRI)));
  const double motion = rad2deg(2.0 * std::acos(std::clamp(maxAbsDot, 0.0, 1.0)));
  if (motion > o.maxMotionDeg)
    return Error(ErrorCode::kPrecondition,
                 fmt("the device moved %.2f deg during registration (limit %.2f deg): hold it still", motion,
                     o.maxMotionDeg));
  std::vector<Quat> qs;
  for (const ImuMeasurement& m : w) qs.push_back(m.qRI.normalized());
  PAONAV_ASSIGN_OR_RETURN(const QuaternionAverage avg, averageQuaternions(qs));
  RegistrationResult r;
  r.qRIMean = avg.mean;
  r.qRP = (avg.mean * qAI->normalized().conjugate()).normalized();
  r.motionDeg = motion;
  r.rmsDeviationDeg = rad2deg(avg.rmsDevRad);
  r.samples = static_cast<int>(w.size());
  r.tStart = w.front().t;
  r.tEnd = w.back().t;
  return r;
}

}  // namespace paonav::host
