#pragma once
// Replays recorded frames: a directory of image files (sorted by name; png,
// pgm, jpg, bmp, tif) or a video file, at the requested fps, as GRAY8,
// stamped with the CLOCK_MONOTONIC time each frame is delivered. Built with
// PAONAV_TRACKER_SIM (OpenCV imgcodecs/videoio); without it create() returns
// kUnsupported.

#include <memory>
#include <string>

#include "paonav/common/clock.h"
#include "paonav/tracker/frame_source.h"

namespace paonav::tracker::images {

struct ImageSourceOptions {
  bool loop = false;      // start again at the end instead of finishing
  bool resize = false;    // scale frames to the configured size (else keep theirs)
};

// True when this build can replay images.
bool imagesSupported();

Result<std::unique_ptr<FrameSource>> createImageSource(const std::string& path, const SourceConfig& config,
                                                       const ImageSourceOptions& options, const Clock& clock);

}  // namespace paonav::tracker::images
