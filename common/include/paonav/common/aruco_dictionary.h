#pragma once
// OpenCV's predefined ArUco dictionaries by name. The values are those of
// cv::aruco::PREDEFINED_DICTIONARY_NAME (stable since OpenCV 3); kept here,
// without OpenCV, so that configs and scenarios are validated where they are
// read and the renderer and the detector share one table (each of them
// static_asserts the values against OpenCV's enum).

#include <string>
#include <string_view>

#include "paonav/common/result.h"

namespace paonav {

// "DICT_4X4_50" -> 0, ..., "DICT_APRILTAG_36h11" -> 20. The error lists the names.
Result<int> arucoDictionaryId(std::string_view name);

}  // namespace paonav
