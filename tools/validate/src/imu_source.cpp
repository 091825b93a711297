#include "paonav/validate/imu_source.h"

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

}  // namespace paonav::validate
