#pragma once
// ArUco marker detection in the paper's two modes (II.F, DESIGN §3):
//   full  a global threshold (Otsu) over the whole frame, used until the
//         marker is found and whenever the ROI search fails;
//   roi   the corners predicted for this frame (orientation from the IMU,
//         position from the last pose; the caller projects them) define a
//         region with a margin, in which adaptive thresholding runs. A large
//         predicted marker is searched in a copy of the region decimated so
//         that it keeps about roiDecimatedSidePx per side (the idea of
//         ArUco3's canonical image, sized by the prediction instead of a
//         fixed prior); decoding and sub-pixel corners use the full image.
//         Quads far from the predicted size are not candidates.
// Candidates are quads of the thresholded image, decoded against an OpenCV
// (4.6 contrib) predefined dictionary; the configured id is kept and its
// corners refined to sub-pixel on the original image.
// Stateless: the caller decides when there is a prediction.

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>

#include "paonav/common/result.h"
#include "paonav/host/detection/detection_mode.h"

namespace paonav::host {

using MarkerCornersPx = std::array<Eigen::Vector2d, 4>;  // image px, aruco order (TL, TR, BR, BL)

// "DICT_4X4_50" ... "DICT_APRILTAG_36h11"; kInvalidArgument for anything else.
Result<cv::Ptr<cv::aruco::Dictionary>> dictionaryByName(const std::string& name);

struct MarkerDetectorOptions {
  std::string dictionary = "DICT_4X4_50";
  int markerId = 7;
  double roiMarginPx = 40.0;          // around the predicted corners' bounding box
  // ROI search: decimate by floor(predicted side / this) (>= 1); <= 0: never.
  double roiDecimatedSidePx = 64.0;
  // ROI search: candidate quads' mean side within [1/r, r] x the predicted side.
  double roiSideRatio = 2.0;
  int globalThreshold = -1;           // 0..255 fixed; < 0: Otsu per frame
  double minSidePx = 10.0;            // smaller quads are not candidates
  double adaptiveC = 7.0;             // adaptiveThreshold offset, gray levels
  double maxErrorCorrectionRate = 0.6;// as aruco's errorCorrectionRate
  double maxBorderErrorRate = 0.35;   // erroneous border cells allowed, fraction
  bool fallbackToFull = true;         // ROI failure -> full frame in the same call
  bool subPixel = true;
};

struct MarkerDetection {
  bool found = false;
  DetectionMode mode = DetectionMode::kNone;  // which search found it
  MarkerCornersPx corners{};          // sub-pixel, aruco order
  bool roiTried = false;              // a prediction was given and searched
  cv::Rect roi;                       // the searched ROI (empty: none)
  int candidates = 0;                 // quads examined
};

class MarkerDetector {
 public:
  // Errors: kInvalidArgument for an unknown dictionary or an id outside it.
  static Result<MarkerDetector> create(const MarkerDetectorOptions& options);

  // gray: CV_8UC1 (any step). predicted: corners expected in this frame.
  // Errors: kInvalidArgument for an empty or non-8-bit image.
  Result<MarkerDetection> detect(const cv::Mat& gray, const std::optional<MarkerCornersPx>& predicted) const;

  const MarkerDetectorOptions& options() const { return options_; }
  int markerBits() const { return dictionary_->markerSize; }

 private:
  MarkerDetector(const MarkerDetectorOptions& o, cv::Ptr<cv::aruco::Dictionary> d) : options_(o), dictionary_(d) {}
  // Where a binary image lies in the full one: pixel (x, y) of the binary
  // image covers full-image pixels offset + [x, x + scale) (decimated by scale).
  struct SearchWindow {
    cv::Point offset;
    int scale = 1;
    double expectedSidePx = 0.0;      // > 0: candidates near this size only (full-image px)
  };
  // Searches the binary image (marker dark = 255); true with the corners
  // (full-image px, before refinement).
  bool search(const cv::Mat& gray, const cv::Mat& binary, const SearchWindow& window, MarkerCornersPx* out,
              int* candidates, const std::optional<MarkerCornersPx>& near) const;
  bool searchRoi(const cv::Mat& gray, const MarkerCornersPx& predicted, double side, MarkerDetection* r) const;
  bool decode(const cv::Mat& gray, std::array<cv::Point2f, 4>& quad, int* id) const;
  void refine(const cv::Mat& gray, MarkerCornersPx* corners) const;

  MarkerDetectorOptions options_;
  cv::Ptr<cv::aruco::Dictionary> dictionary_;
};

}  // namespace paonav::host
