// paonav.v1.DeviceHealth, as paonavd's drainTracker and drainMarker take it
// from a device's "health" topic: parse with the size limit, the link's
// identity and sequence check (DeviceLink::observe), then the health it
// keeps (setHealth) and reports (fill). An input is a sequence of messages
// on one link, so sequence and identity logic see more than one message.
#include <cstddef>
#include <cstdint>

#include "fuzz_support.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/device_link.h"
#include "paonav/v1/health.pb.h"
#include "paonav/v1/nav.pb.h"

using namespace paonav;
using namespace paonav::daemon;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  constexpr size_t kMaxHealthBytes = 64 * 1024;  // daemon_inputs.cpp
  DeviceLink link("marker");
  TimeNs now = 1000 * kNsPerSec;
  for (std::string_view m : fuzz::splitMessages(data, size)) {
    now += 10 * kNsPerMs;
    v1::DeviceHealth h;
    if (!parseMessage(m, &h, kMaxHealthBytes).ok()) {
      link.reject();
      continue;
    }
    if (link.observe("health", h.header(), now, false) == LinkVerdict::kAccepted) link.setHealth(h, now);
    v1::LinkStatus status;
    link.fill(&status, now, 250 * kNsPerMs);
    (void)link.rejectionText();
  }
  return 0;
}
