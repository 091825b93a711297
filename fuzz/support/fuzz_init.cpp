// The libFuzzer prologue every target shares (paonav_add_fuzzer links this
// object into each one): before the first input, the logs go quiet, so a run
// spends its time in the decoder rather than writing one line per refusal.
#include "fuzz_support.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  paonav::fuzz::quietLogs();
  return 0;
}
