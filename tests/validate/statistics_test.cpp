#include <gtest/gtest.h>

#include <cmath>

#include "paonav/validate/statistics.h"

namespace paonav::validate {
namespace {

// Worked by hand: errors 1, -2, 3, -4, 5 (sorted -4, -2, 1, 3, 5).
TEST(Statistics, ErrorStatsMatchAHandCheckedCase) {
  const std::vector<double> e{1, -2, 3, -4, 5};
  auto s = errorStats(e);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->n, 5u);
  EXPECT_DOUBLE_EQ(s->meanAbs, 3.0);
  EXPECT_DOUBLE_EQ(s->rmse, std::sqrt(11.0));
  EXPECT_DOUBLE_EQ(s->maxAbs, 5.0);
  EXPECT_DOUBLE_EQ(s->bias, 0.6);
  EXPECT_DOUBLE_EQ(s->median, 1.0);
  EXPECT_NEAR(s->p5, -3.6, 1e-12);   // index 0.2: -4 + 0.2 * (-2 - -4)
  EXPECT_NEAR(s->p95, 4.6, 1e-12);   // index 3.8: 3 + 0.8 * (5 - 3)
}

TEST(Statistics, PercentileEndpointsAndSingleValue) {
  const std::vector<double> v{3, 1, 2};
  EXPECT_EQ(percentile(v, 0).value(), 1.0);
  EXPECT_EQ(percentile(v, 100).value(), 3.0);
  EXPECT_EQ(percentile(v, 50).value(), 2.0);
  const std::vector<double> one{7};
  EXPECT_EQ(percentile(one, 5).value(), 7.0);
  EXPECT_FALSE(percentile(v, 101).ok());
  EXPECT_FALSE(percentile(std::vector<double>{}, 50).ok());
}

TEST(Statistics, PearsonMatchesAHandCheckedCase) {
  // dx = -1.5 -0.5 0.5 1.5, dy = -3 -1 0 4: sxy 11, sxx 5, syy 26.
  const std::vector<double> x{1, 2, 3, 4}, y{2, 4, 5, 9};
  EXPECT_NEAR(pearson(x, y).value(), 11.0 / std::sqrt(130.0), 1e-12);
  const std::vector<double> neg{9, 5, 4, 2};
  EXPECT_NEAR(pearson(x, neg).value(), -11.0 / std::sqrt(130.0), 1e-12);
}

TEST(Statistics, BadInputIsRefused) {
  EXPECT_FALSE(errorStats(std::vector<double>{}).ok());
  EXPECT_FALSE(errorStats(std::vector<double>{1.0, std::nan("")}).ok());
  const std::vector<double> c{1, 1, 1}, x{1, 2, 3};
  auto r = pearson(c, x);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kDegenerate);
  EXPECT_FALSE(pearson(x, std::vector<double>{1, 2}).ok());
}

}  // namespace
}  // namespace paonav::validate
