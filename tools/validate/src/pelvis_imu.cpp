#include "paonav/validate/pelvis_imu.h"

#include "paonav/common/noise.h"

namespace paonav::validate {
namespace {
constexpr double kGravityMps2 = 9.80665;
}  // namespace

Quat PelvisImu::reading(TimeNs t, uint64_t index) const {
  const ScenarioSpec& spec = scenario_.spec();
  const TimeNs tl = t - msToNs(errors_.latencyMs);  // the output lags the motion
  const Quat qWC = (scenario_.pelvisInWorld(tl) * spec.camInPelvis.q).normalized();
  // Tilt: the fusion maps the accelerometer's biased "up" onto the vertical;
  // the offset is fixed in the body, so the error depends on its orientation
  // (as the marker IMU's, common/src/scenario.cpp).
  const Vec3 upC = qWC.conjugate() * Vec3::UnitZ();
  const Vec3 biasedUpC = (upC * kGravityMps2 + errors_.accelOffsetC).normalized();
  const Quat tilt = Quat::FromTwoVectors(biasedUpC, upC);
  // Heading: the gyro scale error times the rotation about the vertical since
  // time 0. The pelvis turns by fractions of a degree, so the vertical
  // component of the rotation vector is that rotation.
  const Quat qWC0 = (scenario_.pelvisInWorld(0) * spec.camInPelvis.q).normalized();
  const double vertical = logQuat((qWC * qWC0.conjugate()).normalized()).z();
  // R_R'_W turns by -yaw: drift and offset as the marker IMU's; the scale
  // error adds its fraction of the true heading change (reported change
  // (1 + scale) times the true one).
  const double yaw = deg2rad(errors_.yawOffsetDeg + errors_.yawDriftDegPerMin * nsToSec(tl) / 60.0) -
                     errors_.gyroScaleError * vertical;
  const Vec3 noise = gaussian3(spec.seed, kStreamScenarioMotion + 14, index) * deg2rad(errors_.orientationNoiseDeg);
  return (Quat(rotZ(-yaw)) * qWC * tilt * expQuat(noise)).normalized();
}

}  // namespace paonav::validate
