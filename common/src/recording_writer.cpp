#include "paonav/common/recording_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <vector>

#include "paonav/common/log.h"
#include "paonav/common/proto_util.h"
#include "paonav/common/recording_format.h"

namespace paonav {
namespace {

constexpr TimeNs kRetryNs = 5 * kNsPerSec;

Status writeAll(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Error(ErrorCode::kIo, std::strerror(errno), errno);
    bytes.remove_prefix(static_cast<size_t>(n));
  }
  return okStatus();
}

std::string utcStamp(int64_t unixS) {
  const std::time_t t = static_cast<std::time_t>(unixS);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

}  // namespace

RecordingWriter::RecordingWriter(RecordingOptions options, v1::RecordingHeader header)
    : options_(std::move(options)), header_(std::move(header)) {
  header_.set_format(kRecordingFormat);
  header_.set_recording_id(newSessionId());
  header_.set_created_unix_s(unixSeconds());
  thread_ = std::thread([this] { run(); });
}

RecordingWriter::~RecordingWriter() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void RecordingWriter::append(v1::RecordEnvelope& envelope) {
  std::unique_lock lock(mutex_);
  envelope.set_sequence(nextSequence_++);
  ++counters_.records;
  lock.unlock();
  // Serialized and framed outside the lock: the writer thread never waits for a frame's CRC.
  std::string bytes = frameRecord(envelope);
  lock.lock();
  if (counters_.queuedBytes + bytes.size() > options_.maxQueuedBytes) {
    ++counters_.dropped;
    if (problem_.empty()) problem_ = "the disk does not keep up: records dropped";
    return;
  }
  counters_.queuedBytes += bytes.size();
  queue_.push_back({envelope.sequence(), std::move(bytes)});
  lock.unlock();
  wake_.notify_one();
}

std::string RecordingWriter::problem() const {
  std::lock_guard lock(mutex_);
  return problem_;
}

RecordingCounters RecordingWriter::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

std::filesystem::path RecordingWriter::currentFile() const {
  std::lock_guard lock(mutex_);
  return current_;
}

void RecordingWriter::flush() {
  std::unique_lock lock(mutex_);
  const uint64_t ticket = ++flushRequested_;
  wake_.notify_one();
  flushed_.wait(lock, [&] { return flushDone_ >= ticket; });
}

void RecordingWriter::run() {
  const auto& clock = MonotonicClock::instance();
  const auto interval = std::chrono::nanoseconds(msToNs(options_.fsyncIntervalMs));
  std::unique_lock lock(mutex_);
  for (;;) {
    // Wakes for records at once (a crash loses only what was not written);
    // the fsync waits for its interval.
    wake_.wait_for(lock, dirty_ ? interval : std::chrono::nanoseconds(kRetryNs),
                   [&] { return stop_ || !queue_.empty() || flushRequested_ > flushDone_; });
    std::deque<Pending> batch;
    batch.swap(queue_);
    const bool stopping = stop_;
    const uint64_t flushTicket = flushRequested_;
    lock.unlock();
    const TimeNs now = clock.now();
    if (!batch.empty()) writeBatch(batch, now);
    if (dirty_ && (stopping || flushTicket > flushDone_ || now - lastSync_ >= msToNs(options_.fsyncIntervalMs))) sync();
    if (stopping) {
      closeFile();
      lock.lock();
      flushDone_ = flushTicket;
      flushed_.notify_all();
      return;
    }
    lock.lock();
    flushDone_ = flushTicket;
    flushed_.notify_all();
  }
}

void RecordingWriter::writeBatch(std::deque<Pending>& batch, TimeNs now) {
  uint64_t bytes = 0;
  for (const auto& p : batch) bytes += p.bytes.size();
  {
    std::lock_guard lock(mutex_);
    counters_.queuedBytes -= bytes;
  }
  for (size_t i = 0; i < batch.size(); ++i) {
    Pending& p = batch[i];
    if (fd_ >= 0 && fileBytes_ + p.bytes.size() > options_.maxBytes && fileBytes_ > headerBytes_) {
      sync();
      closeFile();
      ++segment_;
    }
    if (fd_ < 0 && (now < retryAt_ || !openFile(p.sequence, now))) {
      std::lock_guard lock(mutex_);
      counters_.dropped += batch.size() - i;
      return;
    }
    if (auto st = writeAll(fd_, p.bytes); !st.ok()) {
      fail("writing " + current_.string(), st.error().sysErrno, batch.size() - i);
      // A partial record is a torn tail the reader skips; the next file starts clean.
      closeFile();
      ++segment_;
      retryAt_ = now + kRetryNs;
      return;
    }
    fileBytes_ += p.bytes.size();
    dirty_ = true;
    std::lock_guard lock(mutex_);
    ++counters_.written;
    counters_.bytesWritten += p.bytes.size();
  }
}

bool RecordingWriter::openFile(uint64_t firstSequence, TimeNs now) {
  std::error_code ec;
  std::filesystem::create_directories(options_.directory, ec);
  if (ec) {
    fail("creating " + options_.directory.string(), ec.value(), 0);
    retryAt_ = now + kRetryNs;
    return false;
  }
  char seg[16];
  std::snprintf(seg, sizeof seg, "%04u", segment_);
  char id[20];
  std::snprintf(id, sizeof id, "%08llx", static_cast<unsigned long long>(header_.recording_id() & 0xffffffffull));
  const auto path = options_.directory /
                    (options_.filePrefix + "-" + utcStamp(header_.created_unix_s()) + "-" + id + "-" + seg + ".rec");
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
  if (fd < 0) {
    fail("creating " + path.string(), errno, 0);
    retryAt_ = now + kRetryNs;
    return false;
  }
  v1::RecordingHeader h = header_;
  h.set_segment(segment_);
  h.set_first_sequence(firstSequence);
  const std::string start = std::string(kRecordingFileMagic) + frameRecord(h);
  if (auto st = writeAll(fd, start); !st.ok()) {
    ::close(fd);
    fail("writing " + path.string(), st.error().sysErrno, 0);
    retryAt_ = now + kRetryNs;
    return false;
  }
  // The new name must survive a power cut too.
  if (const int dir = ::open(options_.directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dir >= 0) {
    (void)::fsync(dir);
    ::close(dir);
  }
  fd_ = fd;
  fileBytes_ = start.size();
  headerBytes_ = start.size();
  dirty_ = true;
  {
    std::lock_guard lock(mutex_);
    current_ = path;
    ++counters_.files;
    problem_.clear();
  }
  PAONAV_LOG(kInfo, "recording") << "recording to " << path.string();
  pruneOldFiles();
  return true;
}

void RecordingWriter::sync() {
  if (fd_ < 0) return;
  if (::fdatasync(fd_) != 0) {
    fail("fdatasync " + current_.string(), errno, 0);
    return;
  }
  dirty_ = false;
  lastSync_ = MonotonicClock::instance().now();
  std::lock_guard lock(mutex_);
  ++counters_.fsyncs;
}

void RecordingWriter::closeFile() {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  fileBytes_ = 0;
  dirty_ = false;
}

void RecordingWriter::pruneOldFiles() {
  if (options_.keep <= 0) return;
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(options_.directory, ec)) {
    const auto name = e.path().filename().string();
    if (e.is_regular_file() && name.starts_with(options_.filePrefix + "-") && name.ends_with(".rec")) files.push_back(e.path());
  }
  // Names start with the UTC time of the recording, then its segment: name order is age order.
  std::sort(files.begin(), files.end());
  const size_t keep = static_cast<size_t>(options_.keep);
  for (size_t i = 0; i + keep < files.size(); ++i) {
    if (files[i] == current_) continue;
    std::filesystem::remove(files[i], ec);
  }
}

void RecordingWriter::fail(std::string what, int err, uint64_t lost) {
  std::string text = what + ": " + (err ? std::strerror(err) : "failed");
  std::lock_guard lock(mutex_);
  counters_.dropped += lost;
  if (text != problem_) {
    PAONAV_LOG(kWarn, "recording") << text << " (navigation goes on; records are lost until it can write)";
  }
  problem_ = std::move(text);
}

}  // namespace paonav
