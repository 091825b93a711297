#include "paonav/tracker/camera/libcamera_source.h"

#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/control_ids.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/property_ids.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>
#include <libcamera/version.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>

#include "paonav/common/log.h"

// libcamera's public API changed after 0.0.x; guard each difference.
#define PAONAV_LIBCAMERA_AT_LEAST(maj, min) \
  (LIBCAMERA_VERSION_MAJOR > (maj) || (LIBCAMERA_VERSION_MAJOR == (maj) && LIBCAMERA_VERSION_MINOR >= (min)))

namespace paonav::tracker::camera {
namespace {

namespace lc = libcamera;
constexpr const char* kLog = "libcamera";

// One mmap'd dmabuf region (RAII).
class Mapping {
 public:
  Mapping() = default;
  Mapping(void* addr, size_t length) : addr_(addr), length_(length) {}
  Mapping(Mapping&& o) noexcept : addr_(std::exchange(o.addr_, nullptr)), length_(o.length_) {}
  Mapping& operator=(Mapping&& o) noexcept {
    if (this != &o) {
      reset();
      addr_ = std::exchange(o.addr_, nullptr);
      length_ = o.length_;
    }
    return *this;
  }
  Mapping(const Mapping&) = delete;
  Mapping& operator=(const Mapping&) = delete;
  ~Mapping() { reset(); }
  const uint8_t* data() const { return static_cast<const uint8_t*>(addr_); }

 private:
  void reset() {
    if (addr_) munmap(addr_, length_);
    addr_ = nullptr;
  }
  void* addr_ = nullptr;
  size_t length_ = 0;
};

std::string devNodes() {
  std::vector<std::string> nodes;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/dev", ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("video", 0) == 0 || n.rfind("media", 0) == 0) nodes.push_back("/dev/" + n);
  }
  std::sort(nodes.begin(), nodes.end());
  if (nodes.empty()) return "no /dev/video* or /dev/media* nodes";
  std::string s;
  for (const auto& n : nodes) s += (s.empty() ? "" : " ") + n;
  return s;
}

std::string describeCamera(const lc::Camera& c) {
  std::string s = c.id();
  const auto& props = c.properties();
  if (auto model = props.get(lc::properties::Model)) s += " (" + std::string(*model) + ")";
  return s;
}

// libcamera logs INFO lines to stderr by default; keep its noise to our
// level. Its logger reads LIBCAMERA_LOG_LEVELS once, when first used, so set
// it before any libcamera call (an operator's own setting wins).
void quietLibcameraLogs() {
  static std::once_flag once;
  std::call_once(once, [] {
    setenv("LIBCAMERA_LOG_LEVELS", log::level() <= log::Level::kDebug ? "*:INFO" : "*:ERROR", 0);
  });
}

std::unique_ptr<lc::CameraConfiguration> generateConfig(lc::Camera& camera) {
#if PAONAV_LIBCAMERA_AT_LEAST(0, 1)
  const std::array<lc::StreamRole, 1> roles{lc::StreamRole::VideoRecording};
  return camera.generateConfiguration(lc::Span<const lc::StreamRole>(roles));
#else
  return camera.generateConfiguration(lc::StreamRoles{lc::StreamRole::VideoRecording});
#endif
}

void setIdentityOrientation(lc::CameraConfiguration& config) {
  // The camera is mounted as calibrated: no flips (Orientation since 0.2).
#if PAONAV_LIBCAMERA_AT_LEAST(0, 2)
  config.orientation = lc::Orientation::Rotate0;
#else
  config.transform = lc::Transform::Identity;
#endif
}

// libcamera documents SensorTimestamp as CLOCK_BOOTTIME while its V4L2
// pipelines pass the driver's CLOCK_MONOTONIC buffer time through; the two
// differ only by time spent in suspend. Map whichever it is to MONOTONIC.
TimeNs sensorTimeToMonotonic(TimeNs ts) {
  timespec mono{}, boot{};
  clock_gettime(CLOCK_MONOTONIC, &mono);
  clock_gettime(CLOCK_BOOTTIME, &boot);
  const TimeNs m = mono.tv_sec * kNsPerSec + mono.tv_nsec;
  const TimeNs b = boot.tv_sec * kNsPerSec + boot.tv_nsec;
  const TimeNs suspended = b - m;
  if (suspended > 10 * kNsPerMs && std::llabs(ts - b) < std::llabs(ts - m)) return ts - suspended;
  return ts;
}

// Shared between the source and the frame holders it hands out, so a frame
// released late never touches a stopped camera.
struct Shared {
  std::mutex mutex;
  std::condition_variable ready;
  std::deque<lc::Request*> completed;
  bool running = false;
  std::shared_ptr<lc::Camera> camera;

  void requeue(lc::Request* r) {
    std::lock_guard lock(mutex);
    if (!running) return;
    r->reuse(lc::Request::ReuseBuffers);
    camera->queueRequest(r);
  }
};

class LibcameraSource final : public FrameSource {
 public:
  LibcameraSource(std::unique_ptr<lc::CameraManager> manager, std::shared_ptr<lc::Camera> camera,
                  const SourceConfig& config)
      : manager_(std::move(manager)), shared_(std::make_shared<Shared>()), config_(config) {
    shared_->camera = std::move(camera);
  }
  ~LibcameraSource() override {
    stop();
    requests_.clear();
    mappings_.clear();
    allocator_.reset();
    if (acquired_) shared_->camera->release();
    shared_->camera.reset();
  }

  Status start() override {
    lc::Camera& cam = *shared_->camera;
    if (cam.acquire() != 0) return Error(ErrorCode::kUnavailable, "camera " + cam.id() + " is in use by another process");
    acquired_ = true;
    PAONAV_TRY(configure());
    PAONAV_TRY(allocate());
    lc::ControlList controls = startControls();
    cam.requestCompleted.connect(this, &LibcameraSource::onRequestCompleted);
    {
      std::lock_guard lock(shared_->mutex);
      shared_->running = true;
    }
    if (const int rc = cam.start(&controls); rc != 0) {
      shared_->running = false;
      return errnoError(ErrorCode::kIo, "starting camera " + cam.id(), -rc);
    }
    started_ = true;
    for (auto& r : requests_)
      if (const int rc = cam.queueRequest(r.get()); rc != 0)
        return errnoError(ErrorCode::kIo, "queueing a capture request", -rc);
    PAONAV_LOG(kInfo, kLog) << describe();
    return okStatus();
  }

  void stop() override {
    if (!started_) return;
    {
      std::lock_guard lock(shared_->mutex);
      shared_->running = false;
      shared_->completed.clear();
    }
    shared_->camera->stop();
    shared_->camera->requestCompleted.disconnect(this);
    started_ = false;
  }

  Result<std::optional<Frame>> next(int timeoutMs) override {
    if (!started_) return Error(ErrorCode::kPrecondition, "camera is not started");
    lc::Request* req = nullptr;
    std::vector<lc::Request*> older;
    {
      std::unique_lock lock(shared_->mutex);
      if (!shared_->ready.wait_for(lock, std::chrono::milliseconds(timeoutMs),
                                   [&] { return !shared_->completed.empty(); }))
        return std::optional<Frame>();
      // The newest frame wins; older completed ones go straight back.
      req = shared_->completed.back();
      shared_->completed.pop_back();
      older.assign(shared_->completed.begin(), shared_->completed.end());
      shared_->completed.clear();
    }
    dropped_ += older.size();
    for (lc::Request* r : older) shared_->requeue(r);
    if (req->status() != lc::Request::RequestComplete) {
      shared_->requeue(req);
      return std::optional<Frame>();
    }
    const auto it = req->buffers().find(stream_);
    if (it == req->buffers().end()) {
      shared_->requeue(req);
      return Error(ErrorCode::kInternal, "completed request without the stream's buffer");
    }
    const lc::FrameBuffer* buffer = it->second;
    const auto& md = buffer->metadata();
    if (md.status != lc::FrameMetadata::FrameSuccess) {
      ++dropped_;
      shared_->requeue(req);
      return std::optional<Frame>();
    }
    if (haveSequence_ && md.sequence > lastSequence_ + 1) dropped_ += md.sequence - lastSequence_ - 1;
    lastSequence_ = md.sequence;
    haveSequence_ = true;

    Frame f;
    f.data = mappings_.at(buffer).data() + buffer->planes()[0].offset % pageSize();
    f.width = static_cast<int>(streamSize_.width);
    f.height = static_cast<int>(streamSize_.height);
    f.stride = static_cast<int>(stride_);
    f.index = md.sequence;
    const lc::ControlList& meta = req->metadata();
    const auto ts = meta.get(lc::controls::SensorTimestamp);
    f.captureTimeNs = sensorTimeToMonotonic(ts ? static_cast<TimeNs>(*ts) : static_cast<TimeNs>(md.timestamp));
    if (auto e = meta.get(lc::controls::ExposureTime)) f.exposureUs = static_cast<uint32_t>(*e);
    if (auto g = meta.get(lc::controls::AnalogueGain)) f.analogueGain = *g;
    if (auto g = meta.get(lc::controls::DigitalGain)) f.digitalGain = *g;
    if (auto d = meta.get(lc::controls::FrameDuration)) f.frameDurationUs = static_cast<uint32_t>(*d);
    // The holder requeues the request when the frame is released.
    std::weak_ptr<Shared> weak = shared_;
    f.holder = std::shared_ptr<const void>(req, [weak](const void* p) {
      if (auto s = weak.lock()) s->requeue(static_cast<lc::Request*>(const_cast<void*>(p)));
    });
    return std::optional<Frame>(std::move(f));
  }

  uint64_t dropped() const override { return dropped_; }

  std::string describe() const override {
    std::ostringstream os;
    os << "libcamera " << libcameraVersion() << " camera " << describeCamera(*shared_->camera) << ", "
       << streamSize_.width << "x" << streamSize_.height << " " << pixelFormat_ << " stride " << stride_ << ", "
       << config_.fps << " fps, " << bufferCount_ << " buffers, exposure "
       << (config_.exposureUs > 0 ? std::to_string(config_.exposureUs) + " us" : std::string("auto")) << ", gain "
       << (config_.analogueGain > 0 ? std::to_string(config_.analogueGain) : std::string("auto"));
    return os.str();
  }

 private:
  static size_t pageSize() { return static_cast<size_t>(sysconf(_SC_PAGESIZE)); }

  Status configure() {
    lc::Camera& cam = *shared_->camera;
    config_lc_ = generateConfig(cam);
    if (!config_lc_ || config_lc_->size() != 1)
      return Error(ErrorCode::kUnsupported, "camera " + cam.id() + " offers no video stream");
    lc::StreamConfiguration& sc = config_lc_->at(0);
    // Prefer a mono format (the Y plane is all we send), then planar YUV.
    const auto offered = sc.formats().pixelformats();
    for (const lc::PixelFormat& want : {lc::formats::R8, lc::formats::YUV420, lc::formats::NV12}) {
      if (std::find(offered.begin(), offered.end(), want) != offered.end()) {
        sc.pixelFormat = want;
        break;
      }
    }
    sc.size = lc::Size(static_cast<unsigned>(config_.width), static_cast<unsigned>(config_.height));
    sc.bufferCount = static_cast<unsigned>(config_.bufferCount);
    setIdentityOrientation(*config_lc_);
    switch (config_lc_->validate()) {
      case lc::CameraConfiguration::Invalid:
        return Error(ErrorCode::kUnsupported, "camera " + cam.id() + " rejects " + std::to_string(config_.width) +
                                                  "x" + std::to_string(config_.height) + " video");
      case lc::CameraConfiguration::Adjusted:
        PAONAV_LOG(kWarn, kLog) << "camera adjusted the stream to " << sc.toString();
        break;
      case lc::CameraConfiguration::Valid:
        break;
    }
    if (sc.pixelFormat != lc::formats::R8 && sc.pixelFormat != lc::formats::YUV420 &&
        sc.pixelFormat != lc::formats::NV12)
      return Error(ErrorCode::kUnsupported, "camera offers no format with a luminance plane (got " +
                                                sc.pixelFormat.toString() + ")");
    if (const int rc = cam.configure(config_lc_.get()); rc != 0)
      return errnoError(ErrorCode::kIo, "configuring camera " + cam.id(), -rc);
    stream_ = sc.stream();
    streamSize_ = sc.size;
    stride_ = sc.stride;
    pixelFormat_ = sc.pixelFormat.toString();
    bufferCount_ = sc.bufferCount;
    return okStatus();
  }

  Status allocate() {
    lc::Camera& cam = *shared_->camera;
    allocator_ = std::make_unique<lc::FrameBufferAllocator>(shared_->camera);
    if (allocator_->allocate(stream_) < 0) return Error(ErrorCode::kIo, "cannot allocate camera buffers");
    for (const auto& buffer : allocator_->buffers(stream_)) {
      const lc::FrameBuffer::Plane& y = buffer->planes()[0];
      // mmap offsets must be page aligned: map from the page holding the plane.
      const size_t base = y.offset - y.offset % pageSize();
      const size_t length = y.offset % pageSize() + y.length;
      void* addr = mmap(nullptr, length, PROT_READ, MAP_SHARED, y.fd.get(), static_cast<off_t>(base));
      if (addr == MAP_FAILED) return errnoError(ErrorCode::kIo, "mmap of a camera buffer");
      mappings_.emplace(buffer.get(), Mapping(addr, length));
      std::unique_ptr<lc::Request> r = cam.createRequest(reinterpret_cast<uint64_t>(buffer.get()));
      if (!r) return Error(ErrorCode::kIo, "cannot create a capture request");
      if (const int rc = r->addBuffer(stream_, buffer.get()); rc != 0)
        return errnoError(ErrorCode::kIo, "adding a buffer to a request", -rc);
      requests_.push_back(std::move(r));
    }
    return okStatus();
  }

  lc::ControlList startControls() {
    lc::Camera& cam = *shared_->camera;
    lc::ControlList c(cam.controls());
    const auto has = [&](const lc::ControlId& id) { return cam.controls().find(&id) != cam.controls().end(); };
    // A fixed frame rate: min = max frame duration (microseconds).
    const auto period = static_cast<int64_t>(1e6 / config_.fps);
    const std::array<int64_t, 2> limits{period, period};
    if (has(lc::controls::FrameDurationLimits))
      c.set(lc::controls::FrameDurationLimits, lc::Span<const int64_t, 2>(limits));
    const bool fixed = config_.exposureUs > 0 || config_.analogueGain > 0;
    if (has(lc::controls::AeEnable)) c.set(lc::controls::AeEnable, !fixed);
    if (config_.exposureUs > 0 && has(lc::controls::ExposureTime))
      c.set(lc::controls::ExposureTime, static_cast<int32_t>(config_.exposureUs));
    if (config_.analogueGain > 0 && has(lc::controls::AnalogueGain))
      c.set(lc::controls::AnalogueGain, static_cast<float>(config_.analogueGain));
    // Autofocus only where the module has a lens driver (e.g. Camera Module 3).
    if (has(lc::controls::AfMode) && config_.autofocus != "off") {
      if (config_.autofocus == "manual") {
        c.set(lc::controls::AfMode, static_cast<int32_t>(lc::controls::AfModeManual));
        if (has(lc::controls::LensPosition))
          c.set(lc::controls::LensPosition, static_cast<float>(config_.lensPosition));
      } else {
        c.set(lc::controls::AfMode, static_cast<int32_t>(config_.autofocus == "auto" ? lc::controls::AfModeAuto
                                                                                      : lc::controls::AfModeContinuous));
      }
    } else if (config_.autofocus != "off") {
      PAONAV_LOG(kInfo, kLog) << "camera has no autofocus; focus is fixed";
    }
    return c;
  }

  // libcamera's thread: hand the request over and return at once.
  void onRequestCompleted(lc::Request* r) {
    if (r->status() == lc::Request::RequestCancelled) return;
    {
      std::lock_guard lock(shared_->mutex);
      if (!shared_->running) return;
      shared_->completed.push_back(r);
    }
    shared_->ready.notify_one();
  }

  std::unique_ptr<lc::CameraManager> manager_;
  std::shared_ptr<Shared> shared_;
  SourceConfig config_;
  std::unique_ptr<lc::CameraConfiguration> config_lc_;
  std::unique_ptr<lc::FrameBufferAllocator> allocator_;
  std::map<const lc::FrameBuffer*, Mapping> mappings_;
  std::vector<std::unique_ptr<lc::Request>> requests_;
  lc::Stream* stream_ = nullptr;
  lc::Size streamSize_;
  unsigned stride_ = 0;
  unsigned bufferCount_ = 0;
  std::string pixelFormat_;
  bool acquired_ = false;
  bool started_ = false;
  bool haveSequence_ = false;
  unsigned lastSequence_ = 0;
  uint64_t dropped_ = 0;
};

Result<std::unique_ptr<lc::CameraManager>> startManager() {
  quietLibcameraLogs();
  auto manager = std::make_unique<lc::CameraManager>();
  if (const int rc = manager->start(); rc != 0) return errnoError(ErrorCode::kIo, "starting libcamera", -rc);
  return manager;
}

}  // namespace

std::string libcameraVersion() {
  return std::to_string(LIBCAMERA_VERSION_MAJOR) + "." + std::to_string(LIBCAMERA_VERSION_MINOR) + "." +
         std::to_string(LIBCAMERA_VERSION_PATCH);
}

Result<std::vector<std::string>> listCameras() {
  PAONAV_ASSIGN_OR_RETURN(auto manager, startManager());
  std::vector<std::string> out;
  for (const auto& c : manager->cameras()) out.push_back(describeCamera(*c));
  manager->stop();
  return out;
}

Result<std::unique_ptr<FrameSource>> createLibcameraSource(const std::string& cameraId, const SourceConfig& config) {
  if (!(config.fps > 0 && config.fps <= 1000)) return Error(ErrorCode::kOutOfRange, "fps must be in (0, 1000]");
  if (config.bufferCount < 2 || config.bufferCount > 32)
    return Error(ErrorCode::kOutOfRange, "buffer count must be in 2..32");
  PAONAV_ASSIGN_OR_RETURN(auto manager, startManager());
  const auto cameras = manager->cameras();
  std::string seen;
  for (const auto& c : cameras) seen += (seen.empty() ? "" : ", ") + describeCamera(*c);
  if (cameras.empty())
    return Error(ErrorCode::kNotFound, "no camera found: libcamera " + libcameraVersion() +
                                           " saw 0 cameras (" + devNodes() +
                                           "); is the camera module connected and enabled?");
  std::shared_ptr<lc::Camera> camera = cameraId.empty() ? cameras.front() : manager->get(cameraId);
  if (!camera)
    return Error(ErrorCode::kNotFound, "no camera found with id '" + cameraId + "'; libcamera sees: " + seen);
  return std::unique_ptr<FrameSource>(new LibcameraSource(std::move(manager), std::move(camera), config));
}

}  // namespace paonav::tracker::camera
