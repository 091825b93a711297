// paonav.v1.ImuSample, as paonavd's onImuMessage takes it from the marker's
// "imu" topic: parse with the size limit, the content checks (finite unit
// quaternion, finite rate: fromProto), clock and link admission (ClockSync
// one-way bound, DeviceLink::admit), then into the workflow (Workflow::onImu:
// the IMU buffer and the host pipeline's fusion). An input is a sequence of
// samples on one link, so ordering, sequence jumps and restarts are reached.
#include <cstddef>
#include <cstdint>

#include "daemon_link.h"
#include "fuzz_support.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/clock_sync.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/device_link.h"
#include "paonav/v1/imu.pb.h"
#include "workflow_rig.h"

using namespace paonav;
using namespace paonav::daemon;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const DaemonConfig config;
  DeviceLink link("marker", fuzz::daemonLinkPolicy(config, config.maxImuAgeMs));
  ClockSync clock;
  fuzz::WorkflowRig rig;
  TimeNs now = 1000 * kNsPerSec;
  for (std::string_view m : fuzz::splitMessages(data, size)) {
    now += 10 * kNsPerMs;
    v1::ImuSample s;
    if (!parseMessage(m, &s, config.maxImuBytes).ok()) continue;
    auto q = fromProto(s.q_r_i());
    auto w = fromProto(s.angular_rate_i());
    if (!q.ok() || !w.ok()) continue;
    if (link.restartsWith(s.header())) clock.reset();
    if (!clock.estimate().valid) clock.observeOneWay(s.header().publish_time_ns(), now);
    const Admission a = link.admit("imu", s.header(), clock.toHost(s.header().capture_time_ns()), now);
    if (!a.accepted()) {
      if (a.eventKind == "timestamp_rejected" && link.rejectedTooOften() && !clock.estimate().fromProbes)
        clock.reset();
      continue;
    }
    clock.observeOneWay(s.header().publish_time_ns(), now);
    if (a.verdict == LinkVerdict::kRestarted) rig.workflow->onImuEpochChange("marker restarted");
    host::ImuMeasurement im;
    im.t = clock.toHost(s.header().capture_time_ns());
    im.qRI = *q;
    im.angularRateI = *w;
    im.calibSys = static_cast<int>(s.calibration().system());
    im.calibGyro = static_cast<int>(s.calibration().gyroscope());
    im.calibAccel = static_cast<int>(s.calibration().accelerometer());
    im.calibMag = static_cast<int>(s.calibration().magnetometer());
    if (rig.workflow->onImu(im).ok()) link.accepted(now);
    (void)rig.workflow->navState(im.t, {});
  }
  return 0;
}
