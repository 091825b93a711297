// Adversarial review of issue 11: text that a device controls reaches the
// surgeon's terminal raw. A DeviceHealth message of level FAULT (up to 64 KiB
// of the device's choosing) becomes the nav reason; `paonav watch` prints
// the reason after "----" and redraws the line in place, so a carriage
// return and ANSI erase in it replace the honest "FAULT ----" line with a
// forged "TRACKING_OPTICAL live" one.
#include <gtest/gtest.h>

#include "render.h"

namespace paonav::cli {
namespace {

TEST(AdversaryNavLine, DeviceControlledReasonTextCannotRewriteTheTerminalLine) {
  v1::NavState nav;
  nav.set_mode(v1::NAV_MODE_FAULT);
  nav.set_live(false);
  nav.set_reason("marker fault: \r\x1b[2KTRACKING_OPTICAL   live  RI  40.0 RA  15.0 (d +0.0/+0.0)");
  const std::string line = navLine(nav);
  for (unsigned char c : line)
    EXPECT_TRUE(c >= 0x20 && c != 0x7f) << "control byte 0x" << std::hex << static_cast<int>(c)
                                        << " from the device reaches the terminal: " << line;
}

}  // namespace
}  // namespace paonav::cli
