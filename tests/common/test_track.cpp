#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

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

// The bucket index gives what a scan of the tables gives, for spans anywhere (before
// the start, across many breaks, inside one stretch, past the end).
TEST(Track, IndexedQueriesMatchAScanOfTheTables) {
  TrackTables t;
  std::mt19937_64 rng(5);
  double x = 0.0;
  while (x < 20000.0) {
    const double len = 5.0 + static_cast<double>(rng() % 2000);
    t.grade_permille.push_back({x, x + len, -1.0 - static_cast<double>(rng() % 12)});
    if (rng() % 3 == 0)
      t.curve_radius_m.push_back(
          {x + 1.0, x + 0.5 * len, 400.0 + static_cast<double>(rng() % 800)});
    t.speed_limit_mps.push_back({x, x + len, kmh_to_mps(50.0 + static_cast<double>(rng() % 40))});
    x += len;
  }
  const Track tr(t);
  // Scan: ∫ (grade + 700/R) over [a, b] from the tables, and the lowest limit there.
  auto scan_line = [&](double a, double b) {
    double sum = 0.0;
    for (const auto& s : t.grade_permille)
      sum += s.value * std::max(0.0, std::min(b, s.to_m) - std::max(a, s.from_m));
    for (const auto& s : t.curve_radius_m)
      sum += 700.0 / s.value * std::max(0.0, std::min(b, s.to_m) - std::max(a, s.from_m));
    return sum / (b - a);
  };
  auto scan_limit = [&](double a, double b) {
    double lo = INFINITY;
    for (const auto& s : t.speed_limit_mps)
      if (s.to_m > a && s.from_m <= b) lo = std::min(lo, s.value);
    return lo;
  };
  for (int k = 0; k < 20000; ++k) {
    const double a = -50.0 + static_cast<double>(rng() % 2000000) * 0.01;
    const double b = a + 1.0 + static_cast<double>(rng() % 300000) * 0.01;
    if (a < 0.0 || b > x) continue;  // beyond the tables the end stretches continue
    ASSERT_NEAR(tr.mean_line_resistance_N_per_kN(a, b), scan_line(a, b), 1e-9) << a << " " << b;
    ASSERT_EQ(tr.min_speed_limit_mps(a, b), scan_limit(a, b)) << a << " " << b;
  }
}

}  // namespace
}  // namespace hhadp
