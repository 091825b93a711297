#include <gtest/gtest.h>

#include <filesystem>

#include "paonav/common/atomic_file.h"

namespace paonav {
namespace {

TEST(AtomicFile, WritesReplacesAndLeavesNoTempFiles) {
  const auto dir = std::filesystem::temp_directory_path() / ("paonav-af-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const auto p = dir / "sub" / "state.json";
  ASSERT_TRUE(writeFileAtomic(p, "one").ok());
  ASSERT_TRUE(writeFileAtomic(p, "two").ok());
  EXPECT_EQ(readFile(p).value(), "two");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(p.parent_path())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  std::filesystem::remove_all(dir);
}

TEST(AtomicFile, FailureLeavesTheOldContents) {
  const auto dir = std::filesystem::temp_directory_path() / ("paonav-af2-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  const auto p = dir / "state.json";
  ASSERT_TRUE(writeFileAtomic(p, "good").ok());
  // A directory where the file should go makes rename fail.
  const auto blocked = dir / "blocked";
  std::filesystem::create_directories(blocked / "x");
  EXPECT_FALSE(writeFileAtomic(blocked, "bad").ok());
  EXPECT_EQ(readFile(p).value(), "good");
  std::filesystem::remove_all(dir);
}

TEST(AtomicFile, ReadMissingIsNotFound) {
  auto r = readFile("/nonexistent/x");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

}  // namespace
}  // namespace paonav
