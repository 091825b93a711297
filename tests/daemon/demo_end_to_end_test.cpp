// The whole system on the simulated devices, driven exactly like the demo:
// tools/demo.sh starts paonav-tracker, paonav-marker and paonavd, runs
// calibrate / register / track through the paonav CLI at the scenario's phase
// times and prints the summary against ground truth. (hil label: one at a
// time, it takes about a minute.)
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <regex>
#include <string>

#include "paonav/common/atomic_file.h"

namespace {

TEST(DemoEndToEnd, TheScriptedWorkflowTracksTheFragmentAgainstGroundTruth) {
  const std::string src = PAONAV_SOURCE_DIR, bin = PAONAV_BINARY_DIR;
  const std::string out = bin + "/tests/daemon/demo_end_to_end.out";
  const std::string cmd = src + "/tools/demo.sh " + bin + " --scenario " + src +
                          "/tests/daemon/short_workflow.toml --size 960x540 >" + out + " 2>&1";
  const int st = std::system(cmd.c_str());
  const std::string text = paonav::readFile(out).valueOr("");
  ASSERT_TRUE(WIFEXITED(st));
  ASSERT_EQ(WEXITSTATUS(st), 0) << text.substr(text.size() > 4000 ? text.size() - 4000 : 0);
  EXPECT_NE(text.find("OK: calibrated marker 7"), std::string::npos);
  EXPECT_NE(text.find("OK: APP registered"), std::string::npos);
  EXPECT_NE(text.find("OK: tracking started"), std::string::npos);
  const std::regex row(R"(radiographic (inclination|anteversion)\s+mean \|err\| ([0-9.]+) deg\s+max ([0-9.]+) deg)");
  int rows = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), row); it != std::sregex_iterator(); ++it) {
    ++rows;
    EXPECT_LT(std::stod((*it)[2]), 1.0) << (*it)[0];  // mean absolute error, degrees
    EXPECT_LT(std::stod((*it)[3]), 3.0) << (*it)[0];  // maximum, degrees
  }
  EXPECT_EQ(rows, 2) << text.substr(text.size() > 2000 ? text.size() - 2000 : 0);
  EXPECT_NE(text.find("TRACKING_OPTICAL"), std::string::npos);
}

}  // namespace
