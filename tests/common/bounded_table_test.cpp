// BoundedTable: per-peer state that strangers create stays within its
// capacity, forgetting the least recently used entry first.
#include "paonav/common/bounded_table.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace paonav {
namespace {

TEST(BoundedTable, ANewKeyPerAttemptNeverGrowsItPastItsCapacity) {
  BoundedTable<int> t(64);
  bool fresh = false;
  for (int i = 0; i < 10000; ++i) {
    t.touch("junk-" + std::to_string(i), &fresh) = i;
    EXPECT_TRUE(fresh);
    ASSERT_LE(t.size(), 64u);
  }
  EXPECT_EQ(t.evicted(), 10000u - 64u);
}

TEST(BoundedTable, TheLeastRecentlyUsedEntryIsForgottenFirstAndSeenBeforeItGoes) {
  BoundedTable<int> t(2);
  bool fresh = false;
  t.touch("a", &fresh) = 1;
  t.touch("b", &fresh) = 2;
  EXPECT_EQ(t.touch("a", &fresh), 1);  // a is now the most recent
  EXPECT_FALSE(fresh);
  std::vector<std::string> gone;
  t.touch("c", &fresh,
          [&](const std::string& k, const int& v) { gone.push_back(k + "=" + std::to_string(v)); }) = 3;
  EXPECT_EQ(gone, std::vector<std::string>{"b=2"});
  EXPECT_EQ(t.touch("a", &fresh), 1);
  EXPECT_FALSE(fresh);
  EXPECT_EQ(t.touch("b", &fresh), 0);  // forgotten: starts again as new
  EXPECT_TRUE(fresh);
}

}  // namespace
}  // namespace paonav
