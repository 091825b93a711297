#pragma once
// SIGTERM / SIGINT handling for the mains: the handler only sets a flag that
// the run loops poll (async-signal-safe), so shutdown is always orderly.

#include <atomic>

namespace paonav {

// Installs handlers for SIGTERM and SIGINT (and ignores SIGPIPE).
void installStopHandlers();
// True once SIGTERM or SIGINT arrived (or requestStop was called).
bool stopRequested();
void requestStop();
// The signal that asked us to stop (0 if none).
int stopSignal();

}  // namespace paonav
