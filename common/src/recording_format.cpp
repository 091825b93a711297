#include "paonav/common/recording_format.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <sstream>

#include "paonav/common/crc32c.h"

namespace paonav {
namespace {

void putU32(std::string* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

uint32_t getU32(std::string_view b, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}

std::string megabytes(uint64_t bytes) {
  std::ostringstream o;
  o.precision(3);
  o << static_cast<double>(bytes) / 1e6 << " MB";
  return o.str();
}

}  // namespace

std::string frameRecord(std::string_view payload) {
  std::string out;
  out.reserve(kRecordOverhead + payload.size());
  putU32(&out, kRecordMagic);
  putU32(&out, static_cast<uint32_t>(payload.size()));
  const uint32_t crc = crc32c(payload, crc32c(std::string_view(out).substr(4, 4)));
  putU32(&out, crc);
  out.append(payload);
  return out;
}

std::string frameRecord(const google::protobuf::MessageLite& message) { return frameRecord(message.SerializeAsString()); }

Result<RecordingReader> RecordingReader::fromBuffer(std::string_view bytes) {
  if (bytes.substr(0, kRecordingFileMagic.size()) != kRecordingFileMagic)
    return Error(ErrorCode::kCorrupt, "not a paonav recording (the file does not start with PAONAVR\\x01)");
  RecordingReader r;
  r.bytes_ = bytes;
  r.init();
  return r;
}

Result<RecordingReader> RecordingReader::fromFd(int fd, const std::string& name) {
  RecordingReader r;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errnoError(ErrorCode::kIo, "reading " + name);
    if (n == 0) break;
    r.owned_.append(buf, static_cast<size_t>(n));
  }
  if (std::string_view(r.owned_).substr(0, kRecordingFileMagic.size()) != kRecordingFileMagic)
    return Error(ErrorCode::kCorrupt, name + " is not a paonav recording (it does not start with PAONAVR\\x01)");
  r.bytes_ = r.owned_;
  r.init();
  return r;
}

Result<RecordingReader> RecordingReader::fromFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errnoError(errno == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIo, "opening " + path);
  auto r = fromFd(fd, path);
  ::close(fd);
  return r;
}

// bytes_ may point into owned_: a moved string keeps its characters only
// when they were on the heap, so the view is rebuilt.
RecordingReader::RecordingReader(RecordingReader&& o) noexcept { *this = std::move(o); }

RecordingReader& RecordingReader::operator=(RecordingReader&& o) noexcept {
  const bool own = !o.owned_.empty() && o.bytes_.data() == o.owned_.data();
  owned_ = std::move(o.owned_);
  bytes_ = own ? std::string_view(owned_) : o.bytes_;
  pos_ = o.pos_;
  header_ = std::move(o.header_);
  stats_ = o.stats_;
  haveSequence_ = o.haveSequence_;
  lastSequence_ = o.lastSequence_;
  return *this;
}

RecordingReader::~RecordingReader() = default;

void RecordingReader::init() {
  pos_ = kRecordingFileMagic.size();
  stats_.bytes = pos_;
  std::string_view payload;
  if (recordAt(pos_, &payload) && header_.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    stats_.headerValid = true;
    stats_.bytes += kRecordOverhead + payload.size();
    pos_ += kRecordOverhead + payload.size();
  } else {
    header_.Clear();
  }
}

bool RecordingReader::recordAt(size_t pos, std::string_view* payload) const {
  if (pos > bytes_.size() || bytes_.size() - pos < kRecordOverhead) return false;
  if (getU32(bytes_, pos) != kRecordMagic) return false;
  const uint32_t length = getU32(bytes_, pos + 4);
  if (length > kMaxRecordBytes || bytes_.size() - pos - kRecordOverhead < length) return false;
  const std::string_view body = bytes_.substr(pos + kRecordOverhead, length);
  if (crc32c(body, crc32c(bytes_.substr(pos + 4, 4))) != getU32(bytes_, pos + 8)) return false;
  *payload = body;
  return true;
}

size_t RecordingReader::resync(size_t from) const {
  std::string magic;
  putU32(&magic, kRecordMagic);
  std::string_view payload;
  for (size_t at = bytes_.find(magic, from); at != std::string_view::npos; at = bytes_.find(magic, at + 1)) {
    if (recordAt(at, &payload)) return at;
  }
  return std::string_view::npos;
}

bool RecordingReader::next(v1::RecordEnvelope* out) {
  while (pos_ < bytes_.size()) {
    std::string_view payload;
    if (!recordAt(pos_, &payload)) {
      const size_t found = resync(pos_ + 1);
      if (found == std::string_view::npos) {
        stats_.tornTailBytes = bytes_.size() - pos_;
        pos_ = bytes_.size();
        return false;
      }
      ++stats_.badRecords;
      stats_.skippedBytes += found - pos_;
      pos_ = found;
      continue;
    }
    const size_t whole = kRecordOverhead + payload.size();
    pos_ += whole;
    if (!out->ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
      ++stats_.unparsable;
      ++stats_.badRecords;
      stats_.skippedBytes += whole;
      continue;
    }
    if (haveSequence_ && out->sequence() <= lastSequence_) {
      ++stats_.duplicates;
      stats_.skippedBytes += whole;
      continue;
    }
    if (haveSequence_) stats_.sequenceGaps += out->sequence() - lastSequence_ - 1;
    haveSequence_ = true;
    lastSequence_ = out->sequence();
    ++stats_.records;
    stats_.bytes += whole;
    return true;
  }
  return false;
}

std::string RecordingReader::summary() const {
  std::ostringstream o;
  o << stats_.records << " records (" << megabytes(stats_.bytes) << ")";
  if (!stats_.headerValid) o << "; header damaged";
  if (stats_.badRecords) o << "; " << stats_.badRecords << " bad records (" << stats_.skippedBytes << " bytes skipped)";
  else if (stats_.skippedBytes) o << "; " << stats_.skippedBytes << " bytes skipped";
  if (stats_.duplicates) o << "; " << stats_.duplicates << " duplicates";
  if (stats_.sequenceGaps) o << "; " << stats_.sequenceGaps << " records missing";
  if (stats_.tornTailBytes) o << "; torn tail of " << stats_.tornTailBytes << " bytes";
  return o.str();
}

}  // namespace paonav
