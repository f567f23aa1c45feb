#pragma once
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace hhadp {

// One stretch of a piecewise-constant track table, [from_m, to_m).
struct TrackSection {
  double from_m = 0.0;
  double to_m = 0.0;
  double value = 0.0;  // grade_permille, radius_m or speed_limit_mps, by table
};

// Raw track tables as read from a scenario (units in the field names).
struct TrackTables {
  std::vector<TrackSection> grade_permille;   // must cover the track without gaps
  std::vector<TrackSection> speed_limit_mps;  // must cover the track without gaps
  std::vector<TrackSection> curve_radius_m;   // curves only; tangent track elsewhere
};

// Piecewise grade, curves and speed limits along the line, with point and span
// queries (MODEL.md §3, §5). Coordinates are metres from the train's tail at t = 0.
// Immutable after construction; queries are O(1) through a bucket index.
class Track {
 public:
  Track() = default;
  // Tables must be validated already (see ValidateTrackTables).
  explicit Track(TrackTables tables);

  double length_m() const { return length_m_; }
  const TrackTables& tables() const { return tables_; }

  double grade_permille_at(double x_m) const;
  double curve_radius_m_at(double x_m) const;  // 0 on tangent track
  double speed_limit_mps_at(double x_m) const;

  // Mean grade over [from_m, to_m] (what a rigid body spanning it feels).
  double mean_grade_permille(double from_m, double to_m) const;
  // Mean specific curve resistance 700/R over [from_m, to_m], in N/kN (MODEL.md §3).
  double mean_curve_resistance_N_per_kN(double from_m, double to_m) const;
  // Mean grade plus mean curve resistance over [from_m, to_m] (‰ ≡ N/kN): the sum of the
  // two above in one lookup (the hot path of every force evaluation).
  double mean_line_resistance_N_per_kN(double from_m, double to_m) const {
    if (to_m - from_m >= 1e-9) {  // inline: a span inside one stretch
      const size_t k = stretch(to_m);
      if (k == 0 || from_m >= breaks_m_[k]) return grade_value_[k] + curve_value_[k];
    }
    return MeanLineResistanceSlow_N_per_kN(from_m, to_m);
  }
  // Lowest speed limit anywhere in [from_m, to_m].
  double min_speed_limit_mps(double from_m, double to_m) const {
    const auto& table = tables_.speed_limit_mps;
    if (!bucket_limit_.empty()) {  // inline: a span inside one section
      size_t j = bucket_limit_[bucket(from_m)];
      while (j < table.size() && table[j].to_m <= from_m) ++j;
      if (j < table.size() && to_m < table[j].to_m && table[j].from_m <= to_m)
        return table[j].value;
    }
    return MinSpeedLimitSlow_mps(from_m, to_m);
  }

  // Track positions where the grade or curvature changes (sorted, unique, with 0 and length).
  const std::vector<double>& profile_breaks_m() const { return breaks_m_; }

 private:
  // Prefix integrals at breaks_m_: I(x) = ∫_0^x q(s) ds for q = grade and 700/R.
  double integral(const std::vector<double>& cumulative, const std::vector<double>& value,
                  double x_m) const;
  double MeanLineResistanceSlow_N_per_kN(double from_m, double to_m) const;
  double MinSpeedLimitSlow_mps(double from_m, double to_m) const;
  // Index into the bucket tables (clamped).
  size_t bucket(double x_m) const {
    const double b = x_m * bucket_per_m_;
    if (!(b > 0.0)) return 0;
    return std::min(bucket_stretch_.size() - 1, static_cast<size_t>(b));
  }
  // The last k with breaks_m_[k] <= x_m (0 before the start), as upper_bound − 1 gives it.
  size_t stretch(double x_m) const {
    size_t k = bucket_stretch_.empty() ? 0 : bucket_stretch_[bucket(x_m)];
    while (k + 1 < breaks_m_.size() && breaks_m_[k + 1] <= x_m) ++k;
    return k;
  }

  TrackTables tables_;
  double length_m_ = 0.0;
  std::vector<double> breaks_m_;
  std::vector<double> grade_value_;  // on [breaks_m_[k], breaks_m_[k+1])
  std::vector<double> curve_value_;  // 700/R on the same stretches
  std::vector<double> grade_cum_;    // ∫ grade at breaks_m_[k]
  std::vector<double> curve_cum_;    // ∫ 700/R at breaks_m_[k]
  // O(1) lookups: equal-width buckets of [0, last break], each with the stretch at its
  // start and the first speed-limit section not ending before it.
  double bucket_per_m_ = 0.0;
  std::vector<std::uint32_t> bucket_stretch_;
  std::vector<std::uint32_t> bucket_limit_;
};

// Checks a table for a scenario file: sorted, non-overlapping, positive values,
// and (if required_cover_m > 0) no gaps over [0, required_cover_m]. Throws InputError
// naming `where` (e.g. "case1.toml: track.grade[2]").
void ValidateTrackTable(const std::vector<TrackSection>& table, const std::string& where,
                        bool gapless, double required_cover_m, bool value_positive);

}  // namespace hhadp
