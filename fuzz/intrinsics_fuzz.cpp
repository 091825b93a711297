// Camera intrinsics (camera.intrinsics in paonavd.toml): OpenCV YAML/XML
// through cv::FileStorage and loadIntrinsicsFile, then what paonavd does at
// start with intrinsics that were accepted: fit them to a frame size (as
// calibrated, and scaled to another size) and create the host pipeline.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_support.h"
#include "paonav/daemon/intrinsics_file.h"
#include "paonav/host/pipeline.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto in = paonav::daemon::loadIntrinsicsFile(paonav::fuzz::writeScratchFile("intrinsics.yaml", paonav::fuzz::asText(data, size)));
  if (!in.ok()) return 0;
  for (auto [w, h] : {std::pair{in->width, in->height}, std::pair{1280, 720}, std::pair{640, 480}}) {
    auto fitted = paonav::daemon::fitIntrinsics(*in, w, h, true);
    if (!fitted.ok()) continue;
    paonav::host::PipelineOptions o;
    o.intrinsics = *fitted;
    (void)paonav::host::Pipeline::create(o);
  }
  return 0;
}
