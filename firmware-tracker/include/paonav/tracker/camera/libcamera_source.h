#pragma once
// The real camera: libcamera, the Y plane of a YUV420/NV12 stream (or a
// mono R8 stream when the pipeline offers one) as GRAY8, straight from the
// mmap'd dmabuf (no copy until encoding), with the sensor's start-of-exposure
// timestamp (SensorTimestamp, CLOCK_MONOTONIC ns) as capture time.
//
// Builds against Debian's libcamera 0.0.3 and Raspberry Pi OS's newer API
// (>= 0.1 / 0.2: generateConfiguration taking a span, Orientation replacing
// Transform): the differences are guarded on <libcamera/version.h> in the
// .cpp only, so nothing here exposes libcamera types.

#include <memory>
#include <string>
#include <vector>

#include "paonav/tracker/frame_source.h"

namespace paonav::tracker::camera {

// The cameras libcamera sees: "id (model, location)" per camera.
Result<std::vector<std::string>> listCameras();

// cameraId: a libcamera camera id, or "" for the first camera. With no
// camera (or no such camera) fails with kNotFound and a message listing what
// libcamera and /dev saw.
Result<std::unique_ptr<FrameSource>> createLibcameraSource(const std::string& cameraId, const SourceConfig& config);

// libcamera's version string ("0.0.3"), for --version and logs.
std::string libcameraVersion();

}  // namespace paonav::tracker::camera
