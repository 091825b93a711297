#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "paonav/common/atomic_file.h"
#include "paonav/validate/box_plot.h"

namespace paonav::validate {
namespace {

TEST(BoxPlot, WritesValidPngAndSvgFiles) {
  BoxPlotData d;
  d.title = "test";
  d.cases = {"P1 L", "P1 R"};
  ErrorStats e;
  e.median = 0.1;
  e.p5 = -0.4;
  e.p95 = 0.6;
  d.anteversion = {{"mekf", {e, e}}, {"paper", {e, e}}};
  d.inclination = d.anteversion;
  const auto dir = std::filesystem::temp_directory_path() / ("paonav-box-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(writeBoxPlot(d, dir / "f.png", dir / "f.svg").ok());
  const std::string png = readFile(dir / "f.png").value();
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const std::string svg = readFile(dir / "f.svg").value();
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(BoxPlot, UnwritablePathIsAnError) {
  BoxPlotData d;
  d.cases = {"a"};
  EXPECT_FALSE(writeBoxPlot(d, "/nonexistent/dir/f.png", "").ok());
}

}  // namespace
}  // namespace paonav::validate
