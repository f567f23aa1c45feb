#include <gtest/gtest.h>

#include "common/track.h"
#include "common/units.h"

namespace hhadp {
namespace {

Track TwoGrades() {
  TrackTables t;
  t.grade_permille = {{0, 1000, -10.0}, {1000, 3000, -6.0}};
  t.speed_limit_mps = {{0, 1500, kmh_to_mps(80)}, {1500, 3000, kmh_to_mps(65)}};
  t.curve_radius_m = {{500, 700, 700.0}};
  return Track(t);
}

TEST(Track, PointQueries) {
  const Track tr = TwoGrades();
  EXPECT_DOUBLE_EQ(tr.grade_permille_at(999.0), -10.0);
  EXPECT_DOUBLE_EQ(tr.grade_permille_at(1000.0), -6.0);
  EXPECT_DOUBLE_EQ(tr.curve_radius_m_at(600.0), 700.0);
  EXPECT_DOUBLE_EQ(tr.curve_radius_m_at(800.0), 0.0);
  EXPECT_NEAR(tr.speed_limit_mps_at(1600.0), kmh_to_mps(65), 1e-12);
}

TEST(Track, SpanMeansAreLengthWeighted) {
  const Track tr = TwoGrades();
  // 500 m at -10 and 500 m at -6 -> -8.
  EXPECT_NEAR(tr.mean_grade_permille(500.0, 1500.0), -8.0, 1e-12);
  // Curve 700/R = 1 N/kN over 200 m of a 1000 m span -> 0.2.
  EXPECT_NEAR(tr.mean_curve_resistance_N_per_kN(0.0, 1000.0), 0.2, 1e-12);
  EXPECT_NEAR(tr.min_speed_limit_mps(1000.0, 1600.0), kmh_to_mps(65), 1e-12);
  EXPECT_NEAR(tr.min_speed_limit_mps(0.0, 1400.0), kmh_to_mps(80), 1e-12);
}

}  // namespace
}  // namespace hhadp
