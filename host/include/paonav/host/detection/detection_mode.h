#pragma once
// Which search found the marker (paper II.F): the full frame with a global
// threshold, or the IMU-predicted ROI with adaptive thresholding. Kept apart
// from marker_detector.h so the Pipeline header does not pull in OpenCV.

namespace paonav::host {

enum class DetectionMode { kNone, kFull, kRoi };
const char* detectionModeName(DetectionMode mode);  // "", "full", "roi"

}  // namespace paonav::host
