#pragma once
// Sub-pixel marker corners from the marker's four edges: points where the
// intensity crosses halfway between the black border and the white quiet
// zone, found along each side's normal, a line fitted to each side, and each
// corner the intersection of its two sides.
//
// Why not cornerSubPix alone: an ArUco corner is an L-corner (black square
// on white), not a checkerboard X-corner; optics blur rounds it, and
// cornerSubPix's gradient criterion then settles inside the square (about
// 0.2 px at 0.7 px blur, measured by paonav-bench's corner_radial_bias_px).
// The halfway crossing of a blurred straight edge does not move with a
// symmetric blur, so the intersection of the fitted edges does not either.
// Each corner uses the halves of its two sides nearest to it, which keeps
// the lens's bending of long sides out of the intersection.

#include <opencv2/core.hpp>

#include "paonav/host/detection/marker_detector.h"

namespace paonav::host {

// corners: a starting estimate within ~1.5 px (aruco order, dark square
// inside); bits: the marker's inner size (4 for DICT_4X4_*). Returns false
// (corners untouched) when an edge cannot be measured: too short, too near
// the image border, or too little contrast.
bool refineCornersFromEdges(const cv::Mat& gray, int bits, MarkerCornersPx* corners);

}  // namespace paonav::host
