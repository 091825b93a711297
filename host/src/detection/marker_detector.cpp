#include "paonav/host/detection/marker_detector.h"

#include "paonav/common/aruco_dictionary.h"
#include "edge_refine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace paonav::host {
namespace {


double sideOf(const MarkerCornersPx& c) {
  double s = 0.0;
  for (size_t i = 0; i < 4; ++i) s += (c[(i + 1) % 4] - c[i]).norm();
  return s / 4.0;
}

int oddAtLeast3(double v) {
  int k = std::max(3, static_cast<int>(std::lround(v)));
  return k | 1;
}

}  // namespace

const char* detectionModeName(DetectionMode mode) {
  switch (mode) {
    case DetectionMode::kNone: return "";
    case DetectionMode::kFull: return "full";
    case DetectionMode::kRoi: return "roi";
  }
  return "";
}

// The shared name table (common/aruco_dictionary.h) follows OpenCV's enum.
static_assert(cv::aruco::DICT_4X4_50 == 0 && cv::aruco::DICT_7X7_1000 == 15 &&
              cv::aruco::DICT_ARUCO_ORIGINAL == 16 && cv::aruco::DICT_APRILTAG_36h11 == 20);

Result<cv::Ptr<cv::aruco::Dictionary>> dictionaryByName(const std::string& name) {
  PAONAV_ASSIGN_OR_RETURN(const int id, arucoDictionaryId(name));
  return cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(id));
}

Result<MarkerDetector> MarkerDetector::create(const MarkerDetectorOptions& o) {
  PAONAV_ASSIGN_OR_RETURN(cv::Ptr<cv::aruco::Dictionary> dict, dictionaryByName(o.dictionary));
  if (o.markerId < 0 || o.markerId >= dict->bytesList.rows)
    return Error(ErrorCode::kInvalidArgument, "marker id " + std::to_string(o.markerId) + " is not in " +
                                                  o.dictionary + " (0.." + std::to_string(dict->bytesList.rows - 1) + ")");
  if (!(o.roiMarginPx >= 0.0)) return Error(ErrorCode::kInvalidArgument, "ROI margin must be >= 0 px");
  if (!(o.roiSideRatio > 1.0))
    return Error(ErrorCode::kInvalidArgument, "roiSideRatio must be > 1 (got " + std::to_string(o.roiSideRatio) + ")");
  return MarkerDetector(o, dict);
}

bool MarkerDetector::decode(const cv::Mat& gray, std::array<cv::Point2f, 4>& quad, int* id) const {
  const int bits = dictionary_->markerSize;
  const int cells = bits + 2;
  constexpr int kCellPx = 6;
  const int side = cells * kCellPx;
  const cv::Point2f dst[4] = {{0.f, 0.f}, {side - 1.f, 0.f}, {side - 1.f, side - 1.f}, {0.f, side - 1.f}};
  const cv::Mat H = cv::getPerspectiveTransform(quad.data(), dst);
  cv::Mat warped;
  cv::warpPerspective(gray, warped, H, cv::Size(side, side), cv::INTER_NEAREST);
  cv::Scalar mean, stddev;
  cv::meanStdDev(warped, mean, stddev);
  if (stddev[0] < 5.0) return false;  // uniform patch: no marker
  cv::threshold(warped, warped, 125, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  // Count white in the inner part of every cell (aruco's 13 % margin).
  const int m = static_cast<int>(std::lround(0.13 * kCellPx));
  cv::Mat cellBits(cells, cells, CV_8UC1);
  for (int y = 0; y < cells; ++y)
    for (int x = 0; x < cells; ++x) {
      const cv::Mat cell = warped(cv::Rect(x * kCellPx + m, y * kCellPx + m, kCellPx - 2 * m, kCellPx - 2 * m));
      cellBits.at<uint8_t>(y, x) = static_cast<size_t>(cv::countNonZero(cell)) * 2 > cell.total() ? 1 : 0;
    }
  int borderErrors = 0;
  for (int k = 0; k < cells; ++k) {
    borderErrors += cellBits.at<uint8_t>(0, k) + cellBits.at<uint8_t>(cells - 1, k);
    if (k > 0 && k < cells - 1) borderErrors += cellBits.at<uint8_t>(k, 0) + cellBits.at<uint8_t>(k, cells - 1);
  }
  if (borderErrors > static_cast<int>(options_.maxBorderErrorRate * bits * bits)) return false;
  int idx = -1, rotation = 0;
  if (!dictionary_->identify(cellBits(cv::Rect(1, 1, bits, bits)), idx, rotation, options_.maxErrorCorrectionRate))
    return false;
  // Same convention as aruco: the first corner becomes the marker's top-left.
  if (rotation != 0) std::rotate(quad.begin(), quad.begin() + 4 - rotation, quad.end());
  *id = idx;
  return true;
}

bool MarkerDetector::search(const cv::Mat& gray, const cv::Mat& binary, const SearchWindow& window,
                            MarkerCornersPx* out, int* candidates, const std::optional<MarkerCornersPx>& near) const {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_LIST, cv::CHAIN_APPROX_NONE);
  const double scale = window.scale;
  const double minSide = options_.minSidePx / scale;  // in binary-image px
  const double minPerimeter = 4.0 * minSide;
  double bestScore = -std::numeric_limits<double>::infinity();
  bool found = false;
  std::vector<cv::Point> poly;
  // Where the search window cuts the image (an ROI edge inside the frame), a
  // marker straddling it thresholds as a quad whose side runs along the cut:
  // it can still decode, with corners on the window's edge. Such a contour is
  // not the marker's outline and is never used (the full frame is searched).
  const cv::Point offset = window.offset;
  const int cutLeft = offset.x > 0 ? 1 : -1, cutTop = offset.y > 0 ? 1 : -1;
  const int cutRight = offset.x + binary.cols * window.scale < gray.cols ? binary.cols - 2 : binary.cols;
  const int cutBottom = offset.y + binary.rows * window.scale < gray.rows ? binary.rows - 2 : binary.rows;
  const auto touchesCut = [&](const std::vector<cv::Point>& c) {
    for (const cv::Point& p : c)
      if (p.x <= cutLeft || p.y <= cutTop || p.x >= cutRight || p.y >= cutBottom) return true;
    return false;
  };
  // A decimated pixel's centre in the full image.
  const cv::Point2f centre(static_cast<float>(offset.x + 0.5 * (scale - 1)),
                           static_cast<float>(offset.y + 0.5 * (scale - 1)));
  for (const auto& c : contours) {
    if (static_cast<double>(c.size()) < minPerimeter) continue;
    if (touchesCut(c)) continue;
    cv::approxPolyDP(c, poly, 0.03 * static_cast<double>(c.size()), true);
    if (poly.size() != 4 || !cv::isContourConvex(poly)) continue;
    double minSide2 = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < 4; ++i) {
      const cv::Point d = poly[i] - poly[(i + 1) % 4];
      minSide2 = std::min(minSide2, static_cast<double>(d.dot(d)));
    }
    if (minSide2 < minSide * minSide) continue;
    if (window.expectedSidePx > 0.0) {
      // The inner cells of the code are quads too; with a predicted size
      // they need not be decoded.
      const double side = 0.25 * scale * cv::arcLength(poly, true);
      if (side * options_.roiSideRatio < window.expectedSidePx || side > options_.roiSideRatio * window.expectedSidePx)
        continue;
    }
    ++*candidates;
    std::array<cv::Point2f, 4> quad;
    for (size_t i = 0; i < 4; ++i) quad[i] = cv::Point2f(poly[i]) * static_cast<float>(scale) + centre;
    // Clockwise in the image (y down), as aruco orders candidates.
    const cv::Point2f v1 = quad[1] - quad[0], v2 = quad[2] - quad[0];
    if (v1.x * v2.y - v1.y * v2.x < 0) std::swap(quad[1], quad[3]);
    int id = -1;
    if (!decode(gray, quad, &id) || id != options_.markerId) continue;
    MarkerCornersPx corners;
    for (size_t i = 0; i < 4; ++i) corners[i] = Eigen::Vector2d(quad[i].x, quad[i].y);
    // The outer contour of the border is the largest decoding quad; with a
    // prediction, the closest one wins.
    double score = sideOf(corners);
    if (near) score = -((corners[0] - (*near)[0]).norm() + (corners[2] - (*near)[2]).norm());
    if (score > bestScore) {
      bestScore = score;
      *out = corners;
      found = true;
    }
  }
  return found;
}

void MarkerDetector::refine(const cv::Mat& gray, MarkerCornersPx* corners) const {
  if (!options_.subPixel) return;
  // Half-window below half a cell, so the bit edges stay out of it.
  const double cell = sideOf(*corners) / (dictionary_->markerSize + 2);
  const int win = std::clamp(static_cast<int>(cell / 2.5), 2, 6);
  std::vector<cv::Point2f> pts;
  for (const auto& c : *corners) pts.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  for (const auto& p : pts)
    if (p.x < win + 1 || p.y < win + 1 || p.x > gray.cols - win - 2 || p.y > gray.rows - win - 2) return;
  cv::cornerSubPix(gray, pts, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
  for (size_t i = 0; i < 4; ++i) (*corners)[i] = Eigen::Vector2d(pts[i].x, pts[i].y);
  // cornerSubPix is the start; the edges remove its inward bias (edge_refine.h).
  (void)refineCornersFromEdges(gray, dictionary_->markerSize, corners);
}

bool MarkerDetector::searchRoi(const cv::Mat& gray, const MarkerCornersPx& predicted, double side,
                               MarkerDetection* r) const {
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& c : predicted) {
    x0 = std::min(x0, c.x());
    y0 = std::min(y0, c.y());
    x1 = std::max(x1, c.x());
    y1 = std::max(y1, c.y());
  }
  const double m = options_.roiMarginPx;
  const cv::Rect want(cv::Point(static_cast<int>(std::floor(std::max(-1e6, x0 - m))),
                                static_cast<int>(std::floor(std::max(-1e6, y0 - m)))),
                      cv::Point(static_cast<int>(std::ceil(std::min(1e6, x1 + m))),
                                static_cast<int>(std::ceil(std::min(1e6, y1 + m)))));
  r->roi = want & cv::Rect(0, 0, gray.cols, gray.rows);
  r->roiTried = true;
  if (r->roi.width <= 2 * options_.minSidePx || r->roi.height <= 2 * options_.minSidePx) return false;
  SearchWindow window;
  window.offset = r->roi.tl();
  window.expectedSidePx = side;
  if (options_.roiDecimatedSidePx > 0.0)
    window.scale = std::max(1, static_cast<int>(side / options_.roiDecimatedSidePx));
  cv::Mat sub = gray(r->roi);
  if (window.scale > 1) {
    // Whole decimated pixels only, so that each covers scale x scale full ones.
    sub = sub(cv::Rect(0, 0, sub.cols / window.scale * window.scale, sub.rows / window.scale * window.scale));
    cv::Mat small;
    cv::resize(sub, small, cv::Size(sub.cols / window.scale, sub.rows / window.scale), 0, 0, cv::INTER_AREA);
    sub = small;
  }
  // The block must be wider than a black run of the code (up to a few
  // cells) or thick black areas threshold as holes.
  const int block = std::min(oddAtLeast3(side / window.scale / 2.0), (std::min(sub.cols, sub.rows) - 1) | 1);
  cv::Mat bin;
  cv::adaptiveThreshold(sub, bin, 255, cv::ADAPTIVE_THRESH_MEAN_C, cv::THRESH_BINARY_INV, std::max(block, 3),
                        options_.adaptiveC);
  if (!search(gray, bin, window, &r->corners, &r->candidates, predicted)) return false;
  r->found = true;
  r->mode = DetectionMode::kRoi;
  return true;
}

Result<MarkerDetection> MarkerDetector::detect(const cv::Mat& gray,
                                               const std::optional<MarkerCornersPx>& predicted) const {
  if (gray.empty() || gray.type() != CV_8UC1)
    return Error(ErrorCode::kInvalidArgument, "marker detection needs a non-empty 8-bit grayscale image");
  MarkerDetection r;
  if (predicted) {
    bool finite = true;
    for (const auto& c : *predicted) finite = finite && c.allFinite();
    const double side = finite ? sideOf(*predicted) : 0.0;
    if (finite && side >= options_.minSidePx && searchRoi(gray, *predicted, side, &r)) {
      refine(gray, &r.corners);
      return r;
    }
    if (!options_.fallbackToFull) return r;
  }
  cv::Mat bin;
  if (options_.globalThreshold >= 0)
    cv::threshold(gray, bin, std::min(options_.globalThreshold, 255), 255, cv::THRESH_BINARY_INV);
  else
    cv::threshold(gray, bin, 0, 255, cv::THRESH_BINARY_INV | cv::THRESH_OTSU);
  if (search(gray, bin, SearchWindow{}, &r.corners, &r.candidates, std::nullopt)) {
    r.found = true;
    r.mode = DetectionMode::kFull;
    refine(gray, &r.corners);
  }
  return r;
}

}  // namespace paonav::host
