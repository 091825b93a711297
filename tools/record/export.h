#pragma once
// paonav-recording export: the nav states and IMU samples of a recording as
// CSV or JSON, and its camera frames as a directory of images that
// `paonav-tracker --camera images:DIR` plays (files sorted by name: JPEG
// frames as received, GRAY8 frames as binary PGM) with an index.csv of their
// times.

#include <string>

#include "paonav/common/result.h"
#include "recording_set.h"

namespace paonav::record {

struct ExportOptions {
  std::string navFile;     // .json: a JSON array; else CSV
  std::string imuFile;
  std::string framesDir;
};

struct ExportCounts {
  uint64_t nav = 0, imu = 0, frames = 0, unparsable = 0;
};

Result<ExportCounts> exportRecording(RecordingSet& set, const ExportOptions& options);

}  // namespace paonav::record
