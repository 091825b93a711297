// Image replay needs OpenCV's imgcodecs/videoio, which this build (without
// PAONAV_TRACKER_SIM, e.g. the arm64 board image) does not link.
#include "paonav/tracker/images/image_source.h"

namespace paonav::tracker::images {

bool imagesSupported() { return false; }

Result<std::unique_ptr<FrameSource>> createImageSource(const std::string& path, const SourceConfig&,
                                                       const ImageSourceOptions&, const Clock&) {
  return Error(ErrorCode::kUnsupported, "--camera images:" + path +
                                            " is not supported in this build (built without PAONAV_TRACKER_SIM, "
                                            "no OpenCV); replay recordings on a build with it");
}

}  // namespace paonav::tracker::images
