// paonav.v1.CameraFrame, as paonavd's processFrame takes it from the
// tracker's "frame" topic: parse with the size limit, the content checks
// before admission (checkFrameHeader), clock and link admission
// (ClockSync one-way bound, DeviceLink::admit), the rolling-shutter time,
// then the pixels (frameImage: the TurboJPEG decode and its size check).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "daemon_link.h"
#include "fuzz_support.h"
#include "paonav/common/proto_util.h"
#include "paonav/daemon/clock_sync.h"
#include "paonav/daemon/config.h"
#include "paonav/daemon/device_link.h"
#include "paonav/daemon/frame_content.h"
#include "paonav/daemon/frame_timing.h"
#include "paonav/v1/frame.pb.h"

using namespace paonav;
using namespace paonav::daemon;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const DaemonConfig config;
  static JpegDecoder jpeg;
  static GrayImage buffer;
  // The host's clock at reception; the clock and link start fresh for
  // every input, as at paonavd's start, so an input reproduces alone.
  const TimeNs now = 1000 * kNsPerSec;
  DeviceLink link("tracker", fuzz::daemonLinkPolicy(config, config.maxFrameAgeMs));
  ClockSync clock;

  v1::CameraFrame f;
  if (!parseMessage(paonav::fuzz::asText(data, size), &f, config.maxFrameBytes)
           .ok())
    return 0;
  if (!checkFrameHeader(f, jpeg).ok()) return 0;
  if (link.restartsWith(f.header())) clock.reset();
  if (!clock.estimate().valid) clock.observeOneWay(f.header().publish_time_ns(), now);
  const Admission a = link.admit("frame", f.header(), clock.toHost(f.header().capture_time_ns()), now);
  if (!a.accepted()) return 0;
  clock.observeOneWay(f.header().publish_time_ns(), now);
  const TimeNs t = clock.toHost(f.header().capture_time_ns());
  (void)markerRowTime(t, {f.row_time_ns(), f.capture_row(), static_cast<int>(f.height())}, f.height() / 3.0);
  auto image = frameImage(f, &jpeg, &buffer);
  if (!image.ok()) return 0;
  // Every pixel the detector would read is readable (ASan checks the reads).
  uint64_t sum = 0;
  for (int y = 0; y < image->height; ++y)
    sum += image->data[static_cast<size_t>(y) * image->stride + image->width - 1];
  return sum == 0xffffffffffffffffULL ? 1 : 0;
}
