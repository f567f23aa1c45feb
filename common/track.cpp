#include "common/track.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {
namespace {

// Value of a piecewise-constant table at x; `fallback` where no section covers x.
double lookup(const std::vector<TrackSection>& table, double x_m, double fallback) {
  auto it = std::upper_bound(table.begin(), table.end(), x_m,
                             [](double x, const TrackSection& s) { return x < s.to_m; });
  if (it != table.end() && it->from_m <= x_m) return it->value;
  // Past the end of a gapless table: hold the last value (the train's head may
  // overrun the track end by rounding at the finish).
  if (it == table.end() && !table.empty() && fallback < 0) return table.back().value;
  return fallback < 0 ? 0.0 : fallback;
}

}  // namespace

Track::Track(TrackTables tables) : tables_(std::move(tables)) {
  length_m_ = tables_.grade_permille.empty() ? 0.0 : tables_.grade_permille.back().to_m;
  breaks_m_.push_back(0.0);
  for (const auto* table : {&tables_.grade_permille, &tables_.curve_radius_m}) {
    for (const auto& s : *table) {
      breaks_m_.push_back(s.from_m);
      breaks_m_.push_back(s.to_m);
    }
  }
  breaks_m_.push_back(length_m_);
  std::sort(breaks_m_.begin(), breaks_m_.end());
  breaks_m_.erase(std::unique(breaks_m_.begin(), breaks_m_.end()), breaks_m_.end());
  grade_cum_.push_back(0.0);
  curve_cum_.push_back(0.0);
  for (size_t k = 0; k + 1 < breaks_m_.size(); ++k) {
    const double mid = 0.5 * (breaks_m_[k] + breaks_m_[k + 1]);
    const double width = breaks_m_[k + 1] - breaks_m_[k];
    grade_value_.push_back(lookup(tables_.grade_permille, mid, -1.0));
    const double radius = lookup(tables_.curve_radius_m, mid, 0.0);
    curve_value_.push_back(radius > 0.0 ? 700.0 / radius : 0.0);
    grade_cum_.push_back(grade_cum_.back() + grade_value_.back() * width);
    curve_cum_.push_back(curve_cum_.back() + curve_value_.back() * width);
  }
  // Beyond the last break the last stretch continues (rounding at the finish line).
  grade_value_.push_back(grade_value_.empty() ? 0.0 : grade_value_.back());
  curve_value_.push_back(curve_value_.empty() ? 0.0 : curve_value_.back());
  // Buckets of equal width over [0, length]: each holds the stretch at its start, so a
  // lookup walks at most the few breaks inside one bucket.
  const double span_m = std::max(1.0, breaks_m_.back());
  const size_t buckets = std::clamp<size_t>(4 * breaks_m_.size(), 1, 4096);
  bucket_per_m_ = static_cast<double>(buckets) / span_m;
  // index[b]: the first i from which `passed(i, x)` is false at the bucket's start x.
  auto fill = [&](std::vector<std::uint32_t>& index, auto passed) {
    index.resize(buckets + 1);
    size_t i = 0;
    for (size_t b = 0; b <= buckets; ++b) {
      const double x = static_cast<double>(b) / bucket_per_m_;
      while (passed(i, x)) ++i;
      index[b] = static_cast<std::uint32_t>(i);
    }
  };
  // The stretch holding x, and the first speed-limit section that may end after x.
  fill(bucket_stretch_,
       [&](size_t k, double x) { return k + 1 < breaks_m_.size() && breaks_m_[k + 1] <= x; });
  const auto& limits = tables_.speed_limit_mps;
  fill(bucket_limit_, [&](size_t j, double x) { return j < limits.size() && limits[j].to_m <= x; });
}

double Track::integral(const std::vector<double>& cumulative, const std::vector<double>& value,
                       double x_m) const {
  if (x_m <= 0.0) return value.front() * x_m;  // before the start: first stretch continues
  const size_t k = stretch(x_m);
  return cumulative[k] + value[k] * (x_m - breaks_m_[k]);
}

double Track::grade_permille_at(double x_m) const {
  return lookup(tables_.grade_permille, x_m, -1.0);
}

double Track::curve_radius_m_at(double x_m) const {
  return lookup(tables_.curve_radius_m, x_m, 0.0);
}

double Track::speed_limit_mps_at(double x_m) const {
  return lookup(tables_.speed_limit_mps, x_m, -1.0);
}

double Track::mean_grade_permille(double from_m, double to_m) const {
  if (to_m - from_m < 1e-9) return grade_permille_at(from_m);
  return (integral(grade_cum_, grade_value_, to_m) - integral(grade_cum_, grade_value_, from_m)) /
         (to_m - from_m);
}

double Track::mean_curve_resistance_N_per_kN(double from_m, double to_m) const {
  if (to_m - from_m < 1e-9) {
    const double r = curve_radius_m_at(from_m);
    return r > 0.0 ? 700.0 / r : 0.0;
  }
  return (integral(curve_cum_, curve_value_, to_m) - integral(curve_cum_, curve_value_, from_m)) /
         (to_m - from_m);
}

double Track::MeanLineResistanceSlow_N_per_kN(double from_m, double to_m) const {
  if (to_m - from_m < 1e-9)
    return mean_grade_permille(from_m, to_m) + mean_curve_resistance_N_per_kN(from_m, to_m);
  // Stretch k holding to_m; a span inside one stretch (the usual case) needs no integral.
  const size_t k = stretch(to_m);
  if (k == 0 || from_m >= breaks_m_[k]) return grade_value_[k] + curve_value_[k];
  // integral() at both ends, with the stretches found once: k for to_m, and for from_m
  // the last break at or before it, a few stretches back at most (one search, not five).
  auto at = [&](const std::vector<double>& cum, const std::vector<double>& value, size_t j,
                double x) { return cum[j] + value[j] * (x - breaks_m_[j]); };
  double grade_from, curve_from;
  if (from_m <= 0.0) {
    grade_from = grade_value_.front() * from_m;
    curve_from = curve_value_.front() * from_m;
  } else {
    size_t j = k - 1;
    while (j > 0 && breaks_m_[j] > from_m) --j;
    grade_from = at(grade_cum_, grade_value_, j, from_m);
    curve_from = at(curve_cum_, curve_value_, j, from_m);
  }
  return (at(grade_cum_, grade_value_, k, to_m) - grade_from +
          at(curve_cum_, curve_value_, k, to_m) - curve_from) /
         (to_m - from_m);
}

double Track::MinSpeedLimitSlow_mps(double from_m, double to_m) const {
  const auto& table = tables_.speed_limit_mps;
  double lowest = std::numeric_limits<double>::infinity();
  size_t i = bucket_limit_.empty() ? 0 : bucket_limit_[bucket(from_m)];
  for (; i < table.size(); ++i) {
    const auto& s = table[i];
    if (s.to_m <= from_m) continue;
    if (s.from_m > to_m) break;
    lowest = std::min(lowest, s.value);
  }
  if (!std::isfinite(lowest)) lowest = speed_limit_mps_at(from_m);
  return lowest;
}

void ValidateTrackTable(const std::vector<TrackSection>& table, const std::string& where,
                        bool gapless, double required_cover_m, bool value_positive) {
  if (gapless && table.empty()) throw InputError(fmt::format("{}: table is empty", where));
  for (size_t i = 0; i < table.size(); ++i) {
    const auto& s = table[i];
    const std::string at = fmt::format("{}[{}]", where, i);
    if (!std::isfinite(s.from_m) || !std::isfinite(s.to_m) || !std::isfinite(s.value))
      throw InputError(fmt::format("{}: values must be finite", at));
    if (s.from_m < 0.0) throw InputError(fmt::format("{}: from_m = {} is negative", at, s.from_m));
    if (s.to_m <= s.from_m)
      throw InputError(
          fmt::format("{}: to_m = {} must be greater than from_m = {}", at, s.to_m, s.from_m));
    if (value_positive && s.value <= 0.0)
      throw InputError(fmt::format("{}: value {} must be > 0", at, s.value));
    if (i > 0) {
      const auto& prev = table[i - 1];
      if (s.from_m < prev.to_m)
        throw InputError(
            fmt::format("{}: from_m = {} overlaps or is not sorted after the previous "
                        "section ending at {}",
                        at, s.from_m, prev.to_m));
      if (gapless && s.from_m > prev.to_m)
        throw InputError(fmt::format("{}: gap between {} and {} m", at, prev.to_m, s.from_m));
    }
  }
  if (gapless && table.front().from_m > 0.0)
    throw InputError(
        fmt::format("{}[0]: table must start at 0 m, starts at {}", where, table.front().from_m));
  if (required_cover_m > 0.0 && table.back().to_m < required_cover_m)
    throw InputError(
        fmt::format("{}: track ends at {} m but must cover route + train length = "
                    "{} m",
                    where, table.back().to_m, required_cover_m));
}

}  // namespace hhadp
