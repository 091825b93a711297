#include "paonav/tracker/images/image_source.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <vector>

namespace paonav::tracker::images {
namespace {

namespace fs = std::filesystem;

bool isImageFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const char* e : {".png", ".pgm", ".ppm", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"})
    if (ext == e) return true;
  return false;
}

class ImageSource final : public FrameSource {
 public:
  ImageSource(std::string path, std::vector<fs::path> files, const SourceConfig& config,
              const ImageSourceOptions& options, const Clock& clock)
      : path_(std::move(path)), files_(std::move(files)), config_(config), options_(options), clock_(clock) {}

  Status start() override {
    if (files_.empty()) {
      if (!video_.open(path_)) return Error(ErrorCode::kNotFound, "cannot open video file " + path_);
    }
    period_ = static_cast<TimeNs>(1e9 / config_.fps);
    nextDue_ = clock_.now();
    running_ = true;
    return okStatus();
  }
  void stop() override {
    running_ = false;
    video_.release();
  }

  Result<std::optional<Frame>> next(int timeoutMs) override {
    if (!running_) return Error(ErrorCode::kPrecondition, "image replay is not started");
    if (finished_) return Error(ErrorCode::kNotFound, "end of replay of " + path_);
    TimeNs now = clock_.now();
    if (now >= nextDue_ + period_) {  // behind: skip the frames whose time passed
      const auto behind = static_cast<uint64_t>((now - nextDue_) / period_);
      dropped_ += behind;
      skip_ += behind;
      nextDue_ += static_cast<TimeNs>(behind) * period_;
    }
    if (nextDue_ - now > static_cast<TimeNs>(timeoutMs) * kNsPerMs) {
      clock_.sleepUntil(now + static_cast<TimeNs>(timeoutMs) * kNsPerMs);
      return std::optional<Frame>();
    }
    clock_.sleepUntil(nextDue_);
    cv::Mat gray;
    PAONAV_TRY(read(&gray));
    if (finished_) return Error(ErrorCode::kNotFound, "end of replay of " + path_);
    auto image = std::make_shared<cv::Mat>(std::move(gray));
    Frame f;
    f.data = image->data;
    f.width = image->cols;
    f.height = image->rows;
    f.stride = static_cast<int>(image->step[0]);
    f.captureTimeNs = nextDue_;
    f.index = index_++;
    f.frameDurationUs = static_cast<uint32_t>(period_ / 1000);
    f.holder = std::move(image);
    nextDue_ += period_;
    return std::optional<Frame>(std::move(f));
  }

  bool finished() const override { return finished_; }
  uint64_t dropped() const override { return dropped_; }
  std::string describe() const override {
    std::ostringstream os;
    os << "image replay of " << path_ << " ("
       << (files_.empty() ? std::string("video") : std::to_string(files_.size()) + " files") << ") at "
       << config_.fps << " fps" << (options_.loop ? ", looping" : "");
    return os.str();
  }

 private:
  Status read(cv::Mat* gray) {
    for (;;) {
      cv::Mat img;
      if (!files_.empty()) {
        if (cursor_ >= files_.size()) {
          if (!options_.loop) {
            finished_ = true;
            return okStatus();
          }
          cursor_ = 0;
        }
        const fs::path& p = files_[cursor_++];
        if (skip_ > 0) {
          --skip_;
          continue;
        }
        img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
        if (img.empty()) return Error(ErrorCode::kCorrupt, "cannot decode image " + p.string());
      } else {
        if (!video_.read(img) || img.empty()) {
          if (!options_.loop || !video_.set(cv::CAP_PROP_POS_FRAMES, 0) || !video_.read(img) || img.empty()) {
            finished_ = true;
            return okStatus();
          }
        }
        if (skip_ > 0) {
          --skip_;
          continue;
        }
        if (img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
        else if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2GRAY);
      }
      if (img.depth() != CV_8U) img.convertTo(img, CV_8U);
      if (options_.resize && (img.cols != config_.width || img.rows != config_.height))
        cv::resize(img, img, cv::Size(config_.width, config_.height), 0, 0, cv::INTER_AREA);
      *gray = img.isContinuous() ? img : img.clone();
      return okStatus();
    }
  }

  std::string path_;
  std::vector<fs::path> files_;
  SourceConfig config_;
  ImageSourceOptions options_;
  const Clock& clock_;
  cv::VideoCapture video_;
  size_t cursor_ = 0;
  uint64_t skip_ = 0;
  bool running_ = false;
  bool finished_ = false;
  TimeNs period_ = 0;
  TimeNs nextDue_ = 0;
  uint64_t index_ = 0;
  uint64_t dropped_ = 0;
};

}  // namespace

bool imagesSupported() { return true; }

Result<std::unique_ptr<FrameSource>> createImageSource(const std::string& path, const SourceConfig& config,
                                                       const ImageSourceOptions& options, const Clock& clock) {
  if (!(config.fps > 0 && config.fps <= 1000)) return Error(ErrorCode::kOutOfRange, "fps must be in (0, 1000]");
  std::error_code ec;
  if (!fs::exists(path, ec)) return Error(ErrorCode::kNotFound, "no such file or directory: " + path);
  std::vector<fs::path> files;
  if (fs::is_directory(path, ec)) {
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && isImageFile(e.path())) files.push_back(e.path());
    if (files.empty()) return Error(ErrorCode::kNotFound, "no image files (png, pgm, jpg, bmp, tif) in " + path);
    std::sort(files.begin(), files.end());
  }
  return std::unique_ptr<FrameSource>(new ImageSource(path, std::move(files), config, options, clock));
}

}  // namespace paonav::tracker::images
