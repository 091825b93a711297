#pragma once
// Camera intrinsics from an OpenCV YAML file (cv::FileStorage, read as YAML
// whatever its name), as written by OpenCV's calibration tools and
// paonav-calibrate-camera: camera_matrix (3x3), distortion_coefficients
// (k1 k2 p1 p2 [k3 ...]), image_width, image_height.

#include <filesystem>

#include "paonav/common/geometry.h"
#include "paonav/common/result.h"

namespace paonav::daemon {

Result<CameraIntrinsics> loadIntrinsicsFile(const std::filesystem::path& path);

// The intrinsics for frames of width x height: the calibrated ones when the
// size matches; scaled (CameraIntrinsics::scaled) when allowScale and the
// aspect ratio agrees within 1 %; otherwise an error that names both sizes
// (a crop or another sensor mode cannot be fixed by scaling).
Result<CameraIntrinsics> fitIntrinsics(const CameraIntrinsics& calibrated, int width, int height,
                                       bool allowScale);

}  // namespace paonav::daemon
