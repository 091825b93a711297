#include "paonav/common/signals.h"

#include <csignal>

namespace paonav {
namespace {
volatile std::sig_atomic_t gStop = 0;
volatile std::sig_atomic_t gSignal = 0;

extern "C" void onStopSignal(int sig) {
  gStop = 1;
  gSignal = sig;
}
}  // namespace

void installStopHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onStopSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking calls return EINTR and loops re-check
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

bool stopRequested() { return gStop != 0; }
void requestStop() { gStop = 1; }
int stopSignal() { return gSignal; }

}  // namespace paonav
