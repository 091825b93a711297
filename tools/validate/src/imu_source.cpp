#include "paonav/validate/imu_source.h"

#include "paonav/common/noise.h"

#include "paonav/marker/bno055/bno055_driver.h"
#include "paonav/marker/sim/sim_bno055.h"

namespace paonav::validate {
namespace {

class ModelSource final : public ImuSource {
 public:
  explicit ModelSource(const Scenario& s) : scenario_(s) {}
  std::optional<ImuSample> sample(TimeNs t) override {
    const ImuReading r = scenario_.imuReading(t);
    ImuSample s;
    s.t = r.t;
    s.qRI = r.qRI;
    s.angularRateI = r.angularRateI;
    return s;
  }
  Quat referenceFix() const override { return Quat::Identity(); }

 private:
  const Scenario& scenario_;
};

// The chip's CLOCK epoch: scenario time 0. The driver boots from 3 s before,
// so it streams by then (650 ms power-on, POST, configuration).
constexpr TimeNs kEpoch = 100 * kNsPerSec;
constexpr TimeNs kBoot = 3 * kNsPerSec;

class RegisterSource final : public ImuSource {
 public:
  explicit RegisterSource(const Scenario& s)
      : clock_(kEpoch - kBoot), chip_(s, clock_, chipOptions()), driver_(chip_, clock_, driverOptions(chip_)) {}

  Status boot() {
    // Run the driver until it streams, at most the boot time.
    while (!driver_.streaming() && clock_.now() < kEpoch) advanceTo(driver_.nextStepTime());
    if (!driver_.streaming())
      return Error(ErrorCode::kTimeout, "simulated BNO055: the driver did not stream within " +
                                            std::to_string(nsToSec(kBoot)) + " s (" + driver_.lastEvent() + ")");
    return okStatus();
  }

  std::optional<ImuSample> sample(TimeNs t) override {
    // Poll until the read of the sample latched at t has happened (the
    // driver polls a few ms after each latch).
    const TimeNs want = kEpoch + t;
    const TimeNs until = want + 8 * kNsPerMs;
    while (clock_.now() < until) {
      const TimeNs next = std::max(driver_.nextStepTime(), clock_.now());
      if (next > until) break;
      if (auto s = advanceTo(next); s && s->captureTimeNs >= want) {
        if (s->captureTimeNs != want) {
          pending_ = s;  // a later sample (this one was missed): keep it for its own time
          return std::nullopt;
        }
        return toSample(*s);
      }
    }
    if (pending_ && pending_->captureTimeNs == want) {
      auto s = toSample(*pending_);
      pending_.reset();
      return s;
    }
    return std::nullopt;
  }

  Quat referenceFix() const override { return chip_.referenceFix(); }

 private:
  static marker::sim::SimBno055Options chipOptions() {
    marker::sim::SimBno055Options o;
    o.epoch = kEpoch;
    o.alreadyPowered = true;
    return o;
  }
  static marker::bno055::DriverOptions driverOptions(const marker::sim::SimBno055& chip) {
    marker::bno055::DriverOptions o;
    o.pollAnchor = kEpoch;
    o.latchTime = [&chip] { return chip.latchTime(); };
    return o;
  }
  std::optional<marker::bno055::Sample> advanceTo(TimeNs t) {
    if (t > clock_.now()) clock_.set(t);
    return driver_.step();
  }
  ImuSample toSample(const marker::bno055::Sample& s) const {
    ImuSample out;
    out.t = s.captureTimeNs - kEpoch;
    out.qRI = s.data.qRI;
    out.angularRateI = s.data.angularRateI;
    out.calibSys = s.data.calibration.system;
    out.calibGyro = s.data.calibration.gyroscope;
    out.calibAccel = s.data.calibration.accelerometer;
    return out;
  }

  ManualClock clock_;
  marker::sim::SimBno055 chip_;
  marker::bno055::Bno055Driver driver_;
  std::optional<marker::bno055::Sample> pending_;
};

}  // namespace

Result<std::unique_ptr<ImuSource>> ImuSource::create(const Scenario& scenario, bool registers) {
  if (!registers) return std::unique_ptr<ImuSource>(std::make_unique<ModelSource>(scenario));
  auto s = std::make_unique<RegisterSource>(scenario);
  PAONAV_TRY(s->boot());
  return std::unique_ptr<ImuSource>(std::move(s));
}

// The pelvis what-if IMU's gravity: the scenario's (common/src/scenario.cpp).
constexpr double kPelvisGravityMps2 = 9.80665;

Quat PelvisImu::reading(TimeNs t, uint64_t index) const {
  const ScenarioSpec& spec = scenario_.spec();
  const TimeNs tl = t - msToNs(errors_.latencyMs);  // the output lags the motion
  const Quat qWC = (scenario_.pelvisInWorld(tl) * spec.camInPelvis.q).normalized();
  // Tilt: the fusion maps the accelerometer's biased "up" onto the vertical;
  // the offset is fixed in the body, so the error depends on its orientation
  // (as the marker IMU's, common/src/scenario.cpp).
  const Vec3 upC = qWC.conjugate() * Vec3::UnitZ();
  const Vec3 biasedUpC = (upC * kPelvisGravityMps2 + errors_.accelOffsetC).normalized();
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
