#pragma once
// A program started by a test. The destructor stops it (SIGTERM, then
// SIGKILL after a grace period) so that a failing assertion never leaves a
// process behind; its stdout and stderr go to a log file the test can print.

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "paonav/common/result.h"

namespace paonav::testing {

class ChildProcess {
 public:
  // argv[0] is the program path. The log file is truncated.
  static Result<ChildProcess> start(const std::vector<std::string>& argv, const std::string& logPath);

  ChildProcess(ChildProcess&& other) noexcept;
  ChildProcess& operator=(ChildProcess&& other) noexcept;
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess();

  pid_t pid() const { return pid_; }
  bool running();
  void signal(int sig);
  // Waits for the exit; the wait status (see waitpid) or nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  // SIGTERM, wait up to grace, then SIGKILL. Returns the exit status.
  std::optional<int> stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));
  // Exit code if it exited normally, -signal if killed by a signal.
  static int exitCode(int waitStatus);
  const std::string& logPath() const { return logPath_; }
  std::string log() const;

 private:
  ChildProcess(pid_t pid, std::string logPath) : pid_(pid), logPath_(std::move(logPath)) {}
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::string logPath_;
};

// Path of a program built in this build tree, e.g. "firmware-marker/paonav-marker".
std::string builtProgram(const std::string& relativePath);

}  // namespace paonav::testing
