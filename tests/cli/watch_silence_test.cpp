// `paonav watch` must not leave the last "live" line on screen while the
// nav stream is silent: past the silence limit the line says NOT LIVE.
#include "watch_silence.h"

#include <gtest/gtest.h>

namespace paonav::cli {
namespace {

TEST(WatchSilence, PastTheLimitTheLineSaysNotLiveAndHowLong) {
  WatchSilence s(msToNs(300));
  EXPECT_TRUE(s.line(secToNs(5)).empty()) << "before the first state --timeout-ms decides";
  s.heard(secToNs(1));
  EXPECT_TRUE(s.line(secToNs(1) + msToNs(300)).empty());
  const std::string stale = s.line(secToNs(1) + msToNs(480));
  EXPECT_EQ(stale.rfind("NOT LIVE", 0), 0u) << stale;
  EXPECT_NE(stale.find("0.5 s"), std::string::npos) << stale;
  EXPECT_EQ(stale.find(" live"), std::string::npos) << stale;
  s.heard(secToNs(2));  // the stream is back: the nav line is drawn again
  EXPECT_TRUE(s.line(secToNs(2) + msToNs(100)).empty());
}

TEST(WatchSilence, ALogGetsOneNotLiveLinePerSilence) {
  WatchSilence s(msToNs(300));
  s.heard(0);
  EXPECT_FALSE(s.firstTimePast(msToNs(200)));
  EXPECT_TRUE(s.firstTimePast(msToNs(400)));
  EXPECT_FALSE(s.firstTimePast(msToNs(900)));
  s.heard(secToNs(1));
  EXPECT_TRUE(s.firstTimePast(secToNs(1) + msToNs(301)));
}

}  // namespace
}  // namespace paonav::cli
