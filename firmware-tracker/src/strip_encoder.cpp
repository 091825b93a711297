#include "paonav/tracker/strip_encoder.h"

#include <barrier>
#include <thread>

namespace paonav::tracker {
namespace {

constexpr int kBlock = 8;  // rows and columns of a grayscale JPEG block (its MCU)
constexpr size_t kMaxRestartInterval = 65535;

uint8_t byteAt(const std::string& s, size_t i) {
  return static_cast<uint8_t>(s[i]);
}
size_t u16At(const std::string& s, size_t i) {
  return (static_cast<size_t>(byteAt(s, i)) << 8) | byteAt(s, i + 1);
}

// Where one strip's parts are: its frame header (SOF0/1), its scan header
// (SOS) and the entropy-coded data between the scan header and the EOI.
struct StripLayout {
  size_t sof = 0, sos = 0, dataBegin = 0, dataEnd = 0;
  int width = 0, height = 0;
};

Result<StripLayout> layoutOf(const std::string& jpeg, size_t index) {
  const std::string which = "strip " + std::to_string(index) + ": ";
  if (jpeg.size() < 4 || byteAt(jpeg, 0) != 0xFF || byteAt(jpeg, 1) != 0xD8)
    return Error(ErrorCode::kCorrupt, which + "not a JPEG (no SOI)");
  if (byteAt(jpeg, jpeg.size() - 2) != 0xFF || byteAt(jpeg, jpeg.size() - 1) != 0xD9)
    return Error(ErrorCode::kCorrupt, which + "does not end with EOI");
  StripLayout l;
  bool haveSof = false;
  size_t i = 2;
  while (i + 4 <= jpeg.size()) {
    if (byteAt(jpeg, i) != 0xFF)
      return Error(ErrorCode::kCorrupt, which + "a segment does not start with a marker");
    const uint8_t marker = byteAt(jpeg, i + 1);
    const size_t length = u16At(jpeg, i + 2);
    if (length < 2 || i + 2 + length > jpeg.size())
      return Error(ErrorCode::kCorrupt, which + "a segment overruns");
    if (marker == 0xC0 || marker == 0xC1) {
      if (length != 8 + 3 || byteAt(jpeg, i + 9) != 1)
        return Error(ErrorCode::kInvalidArgument, which + "not a one-component (grayscale) JPEG");
      // Sampling factors 1x1: a block row is 8 image rows.
      if (byteAt(jpeg, i + 11) != 0x11)
        return Error(ErrorCode::kInvalidArgument, which + "subsampled component");
      l.sof = i;
      l.height = static_cast<int>(u16At(jpeg, i + 5));
      l.width = static_cast<int>(u16At(jpeg, i + 7));
      haveSof = true;
    } else if (marker >= 0xC2 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC) {
      return Error(ErrorCode::kInvalidArgument, which + "not a sequential Huffman JPEG");
    } else if (marker == 0xDD) {
      return Error(ErrorCode::kInvalidArgument, which + "has its own restart interval");
    } else if (marker == 0xDA) {
      if (!haveSof) return Error(ErrorCode::kCorrupt, which + "scan before the frame header");
      l.sos = i;
      l.dataBegin = i + 2 + length;
      l.dataEnd = jpeg.size() - 2;
      return l;
    }
    i += 2 + length;
  }
  return Error(ErrorCode::kCorrupt, which + "no scan (SOS)");
}

}  // namespace

int jpegStripRows(int height, int strips) {
  const int blockRows = (height + kBlock - 1) / kBlock;
  const int perStrip = (blockRows + std::max(strips, 1) - 1) / std::max(strips, 1);
  return std::max(perStrip, 1) * kBlock;
}

Status joinJpegStrips(const std::vector<std::string>& strips, int width, int height, int stripRows,
                      std::string* out) {
  if (strips.empty()) return Error(ErrorCode::kInvalidArgument, "no strips to join");
  if (stripRows <= 0 || stripRows % kBlock != 0)
    return Error(ErrorCode::kInvalidArgument,
                 "strip height " + std::to_string(stripRows) + " is not a multiple of 8");
  const size_t blocksPerRow = static_cast<size_t>((width + kBlock - 1) / kBlock);
  const size_t interval = blocksPerRow * static_cast<size_t>(stripRows / kBlock);
  if (interval > kMaxRestartInterval)
    return Error(ErrorCode::kOutOfRange, "a strip of " + std::to_string(width) + "x" +
                                             std::to_string(stripRows) +
                                             " holds more than 65535 blocks (the largest restart interval)");
  std::vector<StripLayout> layouts;
  StripLayout f;  // the first strip's
  int rows = 0;
  for (size_t k = 0; k < strips.size(); ++k) {
    PAONAV_ASSIGN_OR_RETURN(StripLayout l, layoutOf(strips[k], k));
    const bool last = k + 1 == strips.size();
    if (l.width != width || (!last && l.height != stripRows) ||
        (last && (l.height <= 0 || l.height > stripRows)))
      return Error(ErrorCode::kInvalidArgument,
                   "strip " + std::to_string(k) + " is " + std::to_string(l.width) + "x" +
                       std::to_string(l.height) + ", expected width " + std::to_string(width) + " and " +
                       std::to_string(stripRows) + (last ? " rows at most" : " rows"));
    rows += l.height;
    if (k == 0) f = l;
    layouts.push_back(l);
  }
  if (rows != height)
    return Error(ErrorCode::kInvalidArgument,
                 "the strips hold " + std::to_string(rows) + " rows, the image " + std::to_string(height));
  // The tables and the scan header are the first strip's (the same in every
  // strip: same quality, TurboJPEG's standard Huffman tables).
  const std::string& first = strips.front();
  size_t size = f.dataBegin + 6 + 2;
  for (const StripLayout& l : layouts) size += l.dataEnd - l.dataBegin + 2;
  out->clear();
  out->reserve(size);
  out->append(first, 0, f.sos);
  (*out)[f.sof + 5] = static_cast<char>(height >> 8);
  (*out)[f.sof + 6] = static_cast<char>(height & 0xFF);
  const char dri[6] = {
      '\xFF', '\xDD', 0, 4, static_cast<char>(interval >> 8), static_cast<char>(interval & 0xFF)};
  out->append(dri, sizeof(dri));
  out->append(first, f.sos, f.dataBegin - f.sos);
  for (size_t k = 0; k < strips.size(); ++k) {
    out->append(strips[k], layouts[k].dataBegin, layouts[k].dataEnd - layouts[k].dataBegin);
    // A restart marker between strips (none after the last): RST0..RST7 in turn.
    if (k + 1 < strips.size()) {
      out->push_back('\xFF');
      out->push_back(static_cast<char>(0xD0 + k % 8));
    }
  }
  out->push_back('\xFF');
  out->push_back('\xD9');
  return okStatus();
}

// The compressors and their threads. Strip 0 is encoded by the caller; each
// other strip by its own thread, released and collected by two barriers.
struct StripJpegEncoder::Pool {
  explicit Pool(int n) : start(n), done(n) {}
  ~Pool() {
    if (threads.empty()) return;
    stopping = true;
    start.arrive_and_wait();
    for (auto& t : threads) t.join();
  }
  void work(size_t k) {
    for (;;) {
      start.arrive_and_wait();
      if (stopping) return;
      encodeStrip(k);
      done.arrive_and_wait();
    }
  }
  void encodeStrip(size_t k) {
    const int y0 = static_cast<int>(k) * stripRows;
    if (y0 >= image.height) {
      results[k] = okStatus();
      outputs[k].clear();
      return;
    }
    const GrayView strip{image.data + static_cast<size_t>(y0) * static_cast<size_t>(image.stride),
                         image.width, std::min(stripRows, image.height - y0), image.stride};
    results[k] = encoders[k].encode(strip, quality, &outputs[k]);
  }

  std::vector<JpegEncoder> encoders;
  std::vector<std::string> outputs;
  std::vector<Status> results;
  std::vector<std::thread> threads;
  std::barrier<> start, done;
  bool stopping = false;  // written before `start`, read after it
  // The job, written by the caller before `start`.
  GrayView image;
  int quality = 0;
  int stripRows = 0;
};

StripJpegEncoder::StripJpegEncoder(std::unique_ptr<Pool> pool) : pool_(std::move(pool)) {}
StripJpegEncoder::StripJpegEncoder(StripJpegEncoder&&) noexcept = default;
StripJpegEncoder& StripJpegEncoder::operator=(StripJpegEncoder&&) noexcept = default;
StripJpegEncoder::~StripJpegEncoder() = default;

Result<StripJpegEncoder> StripJpegEncoder::create(int strips) {
  if (strips < 1 || strips > kMaxStrips)
    return Error(ErrorCode::kOutOfRange,
                 "JPEG strips " + std::to_string(strips) + " is outside 1.." + std::to_string(kMaxStrips));
  auto pool = std::make_unique<Pool>(strips);
  for (int k = 0; k < strips; ++k) {
    PAONAV_ASSIGN_OR_RETURN(JpegEncoder e, JpegEncoder::create());
    pool->encoders.push_back(std::move(e));
  }
  pool->outputs.resize(static_cast<size_t>(strips));
  pool->results.resize(static_cast<size_t>(strips), okStatus());
  Pool* p = pool.get();
  for (int k = 1; k < strips; ++k) p->threads.emplace_back([p, k] { p->work(static_cast<size_t>(k)); });
  return StripJpegEncoder(std::move(pool));
}

int StripJpegEncoder::strips() const {
  return static_cast<int>(pool_->encoders.size());
}

Status StripJpegEncoder::encode(const GrayView& image, int quality, std::string* out) {
  if (!pool_) return Error(ErrorCode::kPrecondition, "JPEG strip encoder was moved from");
  Pool& p = *pool_;
  PAONAV_TRY(validateGray(image));
  const int stripRows = jpegStripRows(image.height, strips());
  const auto blocks =
      static_cast<size_t>((image.width + kBlock - 1) / kBlock) * static_cast<size_t>(stripRows / kBlock);
  // One strip: nothing to share. Strips too large for a restart interval (a
  // frame far wider than any sensor here): one compressor.
  if (p.threads.empty() || blocks > kMaxRestartInterval) return p.encoders[0].encode(image, quality, out);
  p.image = image;
  p.quality = quality;
  p.stripRows = stripRows;
  p.start.arrive_and_wait();
  p.encodeStrip(0);
  p.done.arrive_and_wait();
  std::vector<std::string> used;
  for (size_t k = 0; k < p.outputs.size(); ++k) {
    PAONAV_TRY(p.results[k]);
    if (!p.outputs[k].empty()) used.push_back(std::move(p.outputs[k]));
  }
  Status joined = joinJpegStrips(used, image.width, image.height, p.stripRows, out);
  // Give the buffers back so the next frame reuses their capacity.
  for (size_t k = 0; k < used.size(); ++k) p.outputs[k] = std::move(used[k]);
  return joined;
}

}  // namespace paonav::tracker
