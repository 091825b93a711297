#pragma once
// The session recording file format (DESIGN §8; framing documented in
// proto/paonav/v1/recording.proto): the file magic, then records of
//   magic u32 LE | length u32 LE | CRC32C(length bytes + payload) u32 LE | payload
// the first a RecordingHeader, the others RecordEnvelopes.
//
// The reader works on bytes in memory (a buffer, or a file descriptor read to
// its end), never trusts a length, and never stops at a bad record: it looks
// for the next magic whose record checks, counting what it skipped. Bytes
// after the last whole record with no valid record behind them are the torn
// tail of a crash (a write cut short), reported apart from corruption.

#include <cstdint>
#include <string>
#include <string_view>

#include "paonav/common/result.h"
#include "paonav/v1/recording.pb.h"

namespace paonav {

inline constexpr std::string_view kRecordingFileMagic{"PAONAVR\x01", 8};
inline constexpr uint32_t kRecordMagic = 0x52564150;  // "PAVR" little-endian
inline constexpr size_t kRecordOverhead = 12;         // magic, length, crc
inline constexpr uint32_t kMaxRecordBytes = 64u << 20;  // larger lengths are corruption
inline constexpr uint32_t kRecordingFormat = 2;

// One framed record (overhead + payload), ready to append to a file.
std::string frameRecord(std::string_view payload);
std::string frameRecord(const google::protobuf::MessageLite& message);

struct RecordingReadStats {
  uint64_t records = 0;         // envelopes returned
  uint64_t bytes = 0;           // bytes of the file in whole, valid records (magic and header included)
  uint64_t badRecords = 0;      // stretches of bytes that held no valid record (flipped bits, cuts)
  uint64_t skippedBytes = 0;    // bytes in those stretches
  uint64_t duplicates = 0;      // valid records whose sequence was not after the previous one
  uint64_t unparsable = 0;      // CRC right but not a RecordEnvelope (counted in badRecords too)
  uint64_t tornTailBytes = 0;   // after the last valid record: the write a crash cut short
  uint64_t sequenceGaps = 0;    // envelopes missing between two read (the writer dropped them, or bad records)
  bool headerValid = false;
};

class RecordingReader {
 public:
  // Reads from bytes the caller keeps alive while reading. Fails only when
  // the bytes do not start with the file magic (not a recording at all).
  static Result<RecordingReader> fromBuffer(std::string_view bytes);
  // Reads the descriptor to its end into a buffer the reader owns (no seek:
  // pipes work). The caller keeps the descriptor.
  static Result<RecordingReader> fromFd(int fd, const std::string& name = "recording");
  static Result<RecordingReader> fromFile(const std::string& path);

  RecordingReader(RecordingReader&&) noexcept;
  RecordingReader& operator=(RecordingReader&&) noexcept;
  ~RecordingReader();

  // The file's RecordingHeader (stats().headerValid false: it was damaged and
  // this is empty; the envelopes are read all the same).
  const v1::RecordingHeader& header() const { return header_; }
  // The next valid, non-duplicate envelope; false at the end of the bytes.
  bool next(v1::RecordEnvelope* out);
  const RecordingReadStats& stats() const { return stats_; }
  // "1234 records (5.6 MB); 2 bad records (130 bytes skipped); 1 duplicate; torn tail 40 bytes"
  std::string summary() const;

 private:
  RecordingReader() = default;
  void init();
  // The record at pos_ if it is whole and its CRC matches (its payload), else nothing.
  bool recordAt(size_t pos, std::string_view* payload) const;
  // From pos_, the next position whose record checks; npos when none.
  size_t resync(size_t from) const;

  std::string owned_;
  std::string_view bytes_;
  size_t pos_ = 0;
  v1::RecordingHeader header_;
  RecordingReadStats stats_;
  bool haveSequence_ = false;
  uint64_t lastSequence_ = 0;
};

}  // namespace paonav
