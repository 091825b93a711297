#include "recording_set.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

namespace paonav::record {
namespace {

// The header alone: the file magic and the first record, not the whole file.
Result<RecordingFile> describe(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return Error(ErrorCode::kNotFound, "cannot read " + p.string());
  std::string head(kRecordingFileMagic.size() + kRecordOverhead, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  if (head.size() == kRecordingFileMagic.size() + kRecordOverhead) {
    const size_t at = kRecordingFileMagic.size() + 4;
    uint32_t length = 0;
    for (int i = 0; i < 4; ++i) length |= static_cast<uint32_t>(static_cast<unsigned char>(head[at + i])) << (8 * i);
    std::string body(std::min(length, kMaxRecordBytes), '\0');
    in.read(body.data(), static_cast<std::streamsize>(body.size()));
    body.resize(static_cast<size_t>(in.gcount()));
    head += body;
  }
  PAONAV_ASSIGN_OR_RETURN(RecordingReader r, RecordingReader::fromBuffer(head));
  return RecordingFile{p, r.header(), r.stats().headerValid};
}

void add(RecordingReadStats* to, const RecordingReadStats& s) {
  to->records += s.records;
  to->bytes += s.bytes;
  to->badRecords += s.badRecords + (s.headerValid ? 0 : 1);
  to->skippedBytes += s.skippedBytes;
  to->duplicates += s.duplicates;
  to->unparsable += s.unparsable;
  to->tornTailBytes += s.tornTailBytes;
  to->sequenceGaps += s.sequenceGaps;
}

}  // namespace

Result<std::vector<RecordingFile>> listRecordingFiles(const std::filesystem::path& dir) {
  std::error_code ec;
  std::vector<std::filesystem::path> paths;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".rec") paths.push_back(e.path());
  if (ec) return Error(ErrorCode::kIo, "listing " + dir.string() + ": " + ec.message());
  std::sort(paths.begin(), paths.end());
  std::vector<RecordingFile> out;
  for (const auto& p : paths) {
    auto f = describe(p);
    if (f.ok()) out.push_back(std::move(*f));
  }
  return out;
}

Result<RecordingSet> RecordingSet::open(const std::filesystem::path& path) {
  RecordingSet s;
  std::error_code ec;
  const bool isDir = std::filesystem::is_directory(path, ec);
  PAONAV_ASSIGN_OR_RETURN(auto siblings, listRecordingFiles(isDir ? path : path.parent_path().empty() ? "." : path.parent_path()));
  uint64_t id = 0;
  if (isDir) {
    if (siblings.empty()) return Error(ErrorCode::kNotFound, "no recording files (*.rec) in " + path.string());
    // Names start with the recording's UTC start time: the last is the newest.
    id = siblings.back().header.recording_id();
    if (!siblings.back().headerValid || id == 0) s.files_ = {siblings.back()};
  } else {
    PAONAV_ASSIGN_OR_RETURN(RecordingFile f, describe(path));
    // Without a header (or an id) its siblings cannot be told apart: this file alone.
    id = f.headerValid ? f.header.recording_id() : 0;
    s.files_ = {f};
    if (id == 0) siblings.clear();
  }
  // One file per segment: the one named, else the first by name.
  std::map<uint32_t, RecordingFile> bySegment;
  for (auto& f : s.files_) bySegment.emplace(f.header.segment(), f);
  for (auto& f : siblings)
    if (f.headerValid && id != 0 && f.header.recording_id() == id) bySegment.emplace(f.header.segment(), f);
  s.files_.clear();
  for (auto& [segment, f] : bySegment) s.files_.push_back(f);
  if (s.files_.empty()) return Error(ErrorCode::kNotFound, "no recording file for " + path.string());
  s.header_ = s.files_.front().header;
  return s;
}

Result<bool> RecordingSet::next(v1::RecordEnvelope* out) {
  while (index_ < files_.size()) {
    if (!reader_) {
      PAONAV_ASSIGN_OR_RETURN(RecordingReader r, RecordingReader::fromFile(files_[index_].path.string()));
      reader_.emplace(std::move(r));
    }
    const bool got = reader_->next(out);
    total_ = done_;
    add(&total_, reader_->stats());
    if (got) return true;
    done_ = total_;
    reader_.reset();
    ++index_;
  }
  return false;
}

std::string RecordingSet::summary() const {
  std::ostringstream o;
  const auto& s = total_;
  o << s.records << " records, " << s.bytes << " bytes in " << files_.size() << (files_.size() == 1 ? " file" : " files");
  o << "; bad records " << s.badRecords << " (" << s.skippedBytes << " bytes skipped)";
  o << "; duplicates " << s.duplicates << "; missing " << s.sequenceGaps << "; torn tail " << s.tornTailBytes << " bytes";
  return o.str();
}

}  // namespace paonav::record
