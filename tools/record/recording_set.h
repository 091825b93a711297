#pragma once
// One recording as the tools see it: the files paonavd wrote for it (one per
// rotation, found by recording id next to the file named), read in order as
// one stream of envelopes with the reader's counts summed over the files.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "paonav/common/recording_format.h"
#include "paonav/common/result.h"

namespace paonav::record {

struct RecordingFile {
  std::filesystem::path path;
  v1::RecordingHeader header;  // empty when the file's header was damaged
  bool headerValid = false;
};

// Every recording file directly in `dir` (paonavd's recording directory), by name.
Result<std::vector<RecordingFile>> listRecordingFiles(const std::filesystem::path& dir);

class RecordingSet {
 public:
  // `path`: a recording file (its sibling files of the same recording are
  // added, in segment order), or a directory (its newest recording).
  static Result<RecordingSet> open(const std::filesystem::path& path);

  // The first file's header: the configuration and state at the start.
  const v1::RecordingHeader& header() const { return header_; }
  const std::vector<RecordingFile>& files() const { return files_; }
  // Next envelope across the files; false after the last.
  Result<bool> next(v1::RecordEnvelope* out);
  // Counts over the files read so far (a damaged header counts as a bad record).
  const RecordingReadStats& stats() const { return total_; }
  std::string summary() const;

 private:
  std::vector<RecordingFile> files_;
  v1::RecordingHeader header_;
  size_t index_ = 0;
  std::optional<RecordingReader> reader_;
  RecordingReadStats total_;
  RecordingReadStats done_;  // of the files finished
};

}  // namespace paonav::record
