#pragma once
// Writes a session recording (recording_format.h) without ever holding up
// the caller: append() frames the envelope and queues it (a copy, no I/O);
// a writer thread writes the queue as it fills, fdatasync()s at most
// fsyncIntervalMs after a record was written, rotates to a new file past
// maxBytes and deletes the oldest files beyond `keep`. A full disk or an
// unwritable directory loses records (counted, problem() says why) and is
// retried every few seconds; it never blocks or fails append().
//
// What survives a crash of the process: every record written (the writer
// writes as soon as records are queued, so at most the last few ms); a crash
// of the machine: every record up to the last fsync.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "paonav/common/clock.h"
#include "paonav/v1/recording.pb.h"

namespace paonav {

struct RecordingOptions {
  std::filesystem::path directory;      // created when absent
  uint64_t maxBytes = 256ull << 20;     // a file is rotated before it grows past this
  double fsyncIntervalMs = 1000.0;
  int keep = 20;                        // recording files kept in the directory (0: all)
  uint64_t maxQueuedBytes = 64ull << 20;  // beyond this (disk too slow) records are dropped, counted
  std::string filePrefix = "paonav";
};

struct RecordingCounters {
  uint64_t records = 0;        // appended
  uint64_t written = 0;        // written to a file
  uint64_t bytesWritten = 0;
  uint64_t dropped = 0;        // lost: queue full, or the file could not be written
  uint64_t files = 0;          // files opened
  uint64_t fsyncs = 0;
  uint64_t queuedBytes = 0;    // waiting for the writer now
};

class RecordingWriter {
 public:
  // `header`: what every file's header says (the writer fills format,
  // recording_id, segment, created_unix_s and first_sequence).
  RecordingWriter(RecordingOptions options, v1::RecordingHeader header);
  ~RecordingWriter();  // writes what is queued, fsyncs, closes
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Sets the envelope's sequence and queues it. Cheap: a serialization and a
  // queue push under a mutex the writer holds only to swap queues. One
  // thread appends (paonavd's loop): the file's order is the sequence order.
  void append(v1::RecordEnvelope& envelope);
  // Empty while every record was written; else the last failure
  // ("writing /var/lib/paonav/recordings/...: No space left on device").
  std::string problem() const;
  RecordingCounters counters() const;
  std::filesystem::path currentFile() const;
  uint64_t recordingId() const { return header_.recording_id(); }
  // Waits until everything appended so far is written and fsynced (tests, shutdown).
  void flush();

 private:
  struct Pending {
    uint64_t sequence;
    std::string bytes;
  };
  void run();
  void writeBatch(std::deque<Pending>& batch, TimeNs now);
  bool openFile(uint64_t firstSequence, TimeNs now);
  void closeFile();
  void sync();
  void pruneOldFiles();
  void fail(std::string what, int err, uint64_t lost);

  RecordingOptions options_;
  v1::RecordingHeader header_;
  mutable std::mutex mutex_;
  std::condition_variable wake_, flushed_;
  std::deque<Pending> queue_;
  uint64_t nextSequence_ = 1;
  uint64_t flushRequested_ = 0, flushDone_ = 0;
  bool stop_ = false;
  std::string problem_;
  RecordingCounters counters_;
  std::filesystem::path current_;
  // Writer thread only.
  int fd_ = -1;
  uint64_t fileBytes_ = 0, headerBytes_ = 0;  // a file holds one record at least, however large
  uint32_t segment_ = 0;
  bool dirty_ = false;
  TimeNs lastSync_ = 0, retryAt_ = 0;
  std::thread thread_;
};

}  // namespace paonav
