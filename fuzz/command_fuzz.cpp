// paonav.v1.Command, as paonavd's command port (serveCommands) and the
// marker's button (drainMarker) take it: parse with the size limit, then
// the workflow's own validation and state machine (Workflow::handle), and
// the replies it builds (status, nav state, audit state). An input is a
// sequence of commands to one workflow. Between two commands the workflow
// receives 100 ms of a still, calibrated IMU, so the commands that need IMU
// data (register_app's still window) get past their first checks.
#include <cstddef>
#include <cstdint>

#include <nlohmann/json.hpp>

#include "fuzz_support.h"
#include "paonav/common/proto_util.h"
#include "paonav/v1/command.pb.h"
#include "workflow_rig.h"

using namespace paonav;
using namespace paonav::daemon;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  constexpr size_t kMaxCommandBytes = 64 * 1024;  // daemon.cpp, daemon_inputs.cpp
  fuzz::WorkflowRig rig;
  TimeNs t = 1000 * kNsPerSec;
  for (std::string_view m : fuzz::splitMessages(data, size, 16)) {
    for (int i = 0; i < 10; ++i, t += 10 * kNsPerMs) {
      host::ImuMeasurement im;
      im.t = t;
      im.calibSys = im.calibGyro = im.calibAccel = im.calibMag = 3;
      (void)rig.workflow->onImu(im);
    }
    v1::Command c;
    if (!parseMessage(m, &c, kMaxCommandBytes).ok()) continue;
    const v1::CommandReply reply = rig.workflow->handle(c, {});
    (void)reply.SerializeAsString();
    (void)rig.workflow->auditState().dump();
    (void)rig.workflow->status(t, {});
    (void)rig.workflow->summary();
  }
  return 0;
}
