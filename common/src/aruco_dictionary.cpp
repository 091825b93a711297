#include "paonav/common/aruco_dictionary.h"

#include <array>

namespace paonav {
namespace {

constexpr std::array<std::string_view, 21> kNames = {
    "DICT_4X4_50",   "DICT_4X4_100",  "DICT_4X4_250",  "DICT_4X4_1000",       "DICT_5X5_50",
    "DICT_5X5_100",  "DICT_5X5_250",  "DICT_5X5_1000", "DICT_6X6_50",         "DICT_6X6_100",
    "DICT_6X6_250",  "DICT_6X6_1000", "DICT_7X7_50",   "DICT_7X7_100",        "DICT_7X7_250",
    "DICT_7X7_1000", "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9",
    "DICT_APRILTAG_36h10", "DICT_APRILTAG_36h11"};

}  // namespace

Result<int> arucoDictionaryId(std::string_view name) {
  for (size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return static_cast<int>(i);
  return Error(ErrorCode::kInvalidArgument,
               "unknown ArUco dictionary \"" + std::string(name) +
                   "\" (OpenCV predefined names: DICT_4X4_50 .. DICT_7X7_1000, DICT_ARUCO_ORIGINAL, DICT_APRILTAG_*)");
}

}  // namespace paonav
