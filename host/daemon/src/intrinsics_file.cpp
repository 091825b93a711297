#include "paonav/daemon/intrinsics_file.h"

#include <opencv2/core.hpp>

#include <cctype>
#include <cmath>
#include <cstdint>
#include <exception>
#include <string>
#include <string_view>

#include "paonav/common/atomic_file.h"

namespace paonav::daemon {
namespace {

// OpenCV allocates a matrix of the rows x cols its header declares before it
// reads the data, so a damaged header ("rows: 3" garbled into a huge number)
// would ask for gigabytes. The declared size is checked first; a node that
// is absent or not a matrix is left to OpenCV (it reads as empty).
bool declaresAtMost(const cv::FileNode& n, int maxElements) {
  if (!n.isMap()) return true;
  const cv::FileNode rows = n["rows"], cols = n["cols"];
  if (!rows.isInt() || !cols.isInt()) return false;
  const int64_t r = static_cast<int>(rows), c = static_cast<int>(cols);
  return r >= 0 && c >= 0 && r * c <= maxElements;
}

// OpenCV 4.6's parsers are not safe on damaged input (intrinsics_fuzz found
// a NULL dereference in the XML parser, std::length_error escaping and an
// endless loop in the YAML parser), so only text in the block layout OpenCV
// itself writes reaches them: the %YAML:1.0 directive, then lines that are
// blank, "---", comments, "key: value" (a key of letters, digits and '_'),
// or indented continuations of a number list; printable ASCII only. Returns
// the 1-based number of the first line that is none of these, 0 when all are.
size_t firstUnexpectedLine(const std::string& text) {
  constexpr std::string_view kDirective = "%YAML:1.0";
  if (text.compare(0, kDirective.size(), kDirective) != 0) return 1;
  size_t lineNo = 0;
  for (size_t start = 0; start < text.size();) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + start, end - start);
    start = end + 1;
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    for (char c : line)
      if (c < 0x20 || c > 0x7e) return lineNo;
    if (lineNo == 1) {
      if (line != kDirective) return lineNo;
      continue;
    }
    const size_t indent = line.find_first_not_of(' ');
    if (indent == std::string_view::npos || line == "---" || line[indent] == '#') continue;
    const std::string_view rest = line.substr(indent);
    size_t k = 0;
    while (k < rest.size() && (std::isalnum(static_cast<unsigned char>(rest[k])) || rest[k] == '_')) ++k;
    const bool keyValue =
        k > 0 && k < rest.size() && rest[k] == ':' && (k + 1 == rest.size() || rest[k + 1] == ' ');
    const bool numbers =
        indent > 0 && rest.find_first_not_of("0123456789+-.eE, []") == std::string_view::npos;
    if (!keyValue && !numbers) return lineNo;
  }
  return 0;
}

}  // namespace

Result<CameraIntrinsics> loadIntrinsicsFile(const std::filesystem::path& path) {
  const std::string name = path.string();
  if (name.empty()) return Error(ErrorCode::kInvalidArgument, "no camera intrinsics file configured (camera.intrinsics)");
  if (!std::filesystem::exists(path)) return Error(ErrorCode::kNotFound, name + ": no such intrinsics file");
  // An intrinsics file is a few hundred bytes; anything near the limit is not one.
  auto text = readFile(path, 1 << 20);
  if (!text.ok()) return text.error().wrap("camera intrinsics");
  // A damaged file must be refused, not crash or hang paonavd at start.
  if (const size_t bad = firstUnexpectedLine(*text); bad != 0)
    return Error(ErrorCode::kCorrupt,
                 name + ": line " + std::to_string(bad) +
                     " is not in the layout of an OpenCV YAML file (%YAML:1.0, key: value)");
  try {
    cv::FileStorage fs(*text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) return Error(ErrorCode::kCorrupt, name + ": not an OpenCV YAML file");
    // 3x3, and at most OpenCV's 14 distortion coefficients (as 1xN or Nx1).
    if (!declaresAtMost(fs["camera_matrix"], 9)) return Error(ErrorCode::kCorrupt, name + ": camera_matrix is not 3x3");
    if (!declaresAtMost(fs["distortion_coefficients"], 14))
      return Error(ErrorCode::kCorrupt, name + ": distortion_coefficients has more than 14 values");
    cv::Mat k, d;
    fs["camera_matrix"] >> k;
    fs["distortion_coefficients"] >> d;
    int width = 0, height = 0;
    fs["image_width"] >> width;
    fs["image_height"] >> height;
    if (k.empty() || k.rows != 3 || k.cols != 3)
      return Error(ErrorCode::kCorrupt, name + ": camera_matrix missing or not 3x3");
    if (width <= 0 || height <= 0)
      return Error(ErrorCode::kCorrupt, name + ": image_width/image_height missing or not positive");
    k.convertTo(k, CV_64F);
    CameraIntrinsics in;
    in.width = width;
    in.height = height;
    in.fx = k.at<double>(0, 0);
    in.fy = k.at<double>(1, 1);
    in.cx = k.at<double>(0, 2);
    in.cy = k.at<double>(1, 2);
    if (!d.empty()) {
      d.convertTo(d, CV_64F);
      d = d.reshape(1, 1);
      if (d.cols < 4) return Error(ErrorCode::kCorrupt, name + ": distortion_coefficients needs at least 4 values");
      for (int i = 0; i < 5 && i < d.cols; ++i) in.dist[static_cast<size_t>(i)] = d.at<double>(0, i);
      for (int i = 5; i < d.cols; ++i)
        if (d.at<double>(0, i) != 0.0)
          return Error(ErrorCode::kUnsupported, name + ": only the 5-coefficient distortion model is supported");
    }
    if (!(in.fx > 0 && in.fy > 0 && std::isfinite(in.cx) && std::isfinite(in.cy)))
      return Error(ErrorCode::kCorrupt, name + ": camera_matrix has non-positive focal lengths");
    return in;
  } catch (const cv::Exception& e) {
    return Error(ErrorCode::kCorrupt, name + ": " + e.what());
  } catch (const std::exception& e) {
    // OpenCV's parser also lets standard exceptions out.
    return Error(ErrorCode::kCorrupt, name + ": not a readable OpenCV YAML file (" + e.what() + ")");
  }
}

Result<CameraIntrinsics> fitIntrinsics(const CameraIntrinsics& calibrated, int width, int height,
                                       bool allowScale) {
  if (width <= 0 || height <= 0) return Error(ErrorCode::kInvalidArgument, "frame size is not positive");
  if (width == calibrated.width && height == calibrated.height) return calibrated;
  const std::string sizes = std::to_string(width) + "x" + std::to_string(height) + " frames, intrinsics calibrated at " +
                            std::to_string(calibrated.width) + "x" + std::to_string(calibrated.height);
  if (!allowScale) return Error(ErrorCode::kInvalidArgument, sizes + " (camera.size_mismatch = \"refuse\")");
  const double a = static_cast<double>(width) / height;
  const double b = static_cast<double>(calibrated.width) / calibrated.height;
  if (std::abs(a / b - 1.0) > 0.01)
    return Error(ErrorCode::kInvalidArgument, sizes + ": aspect ratios differ, scaling would be wrong");
  return calibrated.scaled(width, height);
}

}  // namespace paonav::daemon
