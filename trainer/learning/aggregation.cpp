#include "trainer/learning/aggregation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/track.h"
#include "common/units.h"

namespace hhadp {

void AggregationConfig::Validate(const std::string& where) const {
  auto nonneg = [&](const char* key, double v) {
    if (!(v >= 0.0) || !std::isfinite(v))
      throw InputError(
          fmt::format("{}: aggregation.{} = {}: must be a finite number >= 0", where, key, v));
  };
  if (epoch_width < 0)
    throw InputError(
        fmt::format("{}: aggregation.epoch_width = {}: must be >= 0", where, epoch_width));
  nonneg("distance_width_m", distance_width_m);
  nonneg("speed_width_kmh", speed_width_kmh);
  nonneg("speed_min_kmh", speed_min_kmh);
  nonneg("timer_width_s", timer_width_s);
  nonneg("slack_width_s", slack_width_s);
  if (slack_width_s > 0 && !(slack_max_s > slack_min_s))
    throw InputError(fmt::format("{}: aggregation.slack_max_s = {}: must exceed slack_min_s = {}",
                                 where, slack_max_s, slack_min_s));
  if (speed_width_kmh > 0 && !(speed_max_kmh > speed_min_kmh))
    throw InputError(
        fmt::format("{}: aggregation.speed_max_kmh = {}: must exceed speed_min_kmh = {}", where,
                    speed_max_kmh, speed_min_kmh));
  if (dynamic_brake_levels.empty() || dynamic_brake_levels.size() > 32)
    throw InputError(
        fmt::format("{}: aggregation.dynamic_brake_levels: {} levels: needs between 1 and 32",
                    where, dynamic_brake_levels.size()));
  for (size_t i = 0; i < dynamic_brake_levels.size(); ++i) {
    const double f = dynamic_brake_levels[i];
    if (!(f >= 0.0 && f <= 1.0) || (i > 0 && !(f > dynamic_brake_levels[i - 1])))
      throw InputError(fmt::format(
          "{}: aggregation.dynamic_brake_levels[{}] = {}: levels are fractions of F_max in "
          "[0, 1], strictly increasing",
          where, i, f));
  }
}

std::string Axis::name() const {
  switch (feature) {
    case Feature::kEpoch:
    case Feature::kDistance:
    case Feature::kTimeSlack:
    case Feature::kDynamicBrake:
      return std::string(ToString(feature));
    default:
      return fmt::format("{}_g{}", std::string(ToString(feature)), index + 1);
  }
}

std::string Axis::unit() const {
  switch (feature) {
    case Feature::kEpoch:
      return "epoch";
    case Feature::kDistance:
      return "m";
    case Feature::kGroupSpeed:
      return "km/h";
    case Feature::kNotch:
      return "kPa";
    case Feature::kRuleTimer:
    case Feature::kTimeSlack:
      return "s";
    case Feature::kDynamicBrake:
      return "fraction of F_max";
  }
  return "";
}

std::vector<double> Axis::edges_export(const Scenario& scenario) const {
  std::vector<double> e;
  if (feature == Feature::kNotch) return scenario.brake.notches_kPa;
  if (feature == Feature::kDynamicBrake) return levels;
  double scale = 1.0;
  if (feature == Feature::kGroupSpeed) scale = kKmhPerMps;
  for (std::uint32_t k = 0; k <= bins; ++k) e.push_back((lo + k * width) * scale);
  return e;
}

namespace {

std::uint32_t UniformBins(double span, double width) {
  const double b = std::ceil(span / width - 1e-9);
  if (!(b >= 1.0) || b > 1e9)
    throw InputError(fmt::format("aggregation: {} bins of width {} is out of range", b, width));
  return static_cast<std::uint32_t>(b);
}

}  // namespace

Aggregation::Aggregation(const AggregationConfig& config, const Scenario& scenario)
    : config_(config) {
  config_.Validate(scenario.name);
  const int n = scenario.train.groups();
  const auto& rp = scenario.rules;
  trip_time_s_ = scenario.trip.trip_time_s;
  BuildTimeToGoAtLimit(scenario);
  hold_cap_s_ = rp.min_hold_s;
  fill_cap_s_ = rp.air_filled_time_s;
  if (scenario.train.dynamic_brake == DynamicBrakeMode::kControlled)
    db_levels_ = config_.dynamic_brake_levels;
  // Tied groups (same_notch_all_groups) share one rule state: one notch and timer axis.
  per_group_rules_ = !rp.same_notch_all_groups;
  auto add = [&](Feature f, int index, double lo, double width, std::uint32_t bins, double cap) {
    axes_.push_back(Axis{f, index, lo, width, bins, cap, {}});
  };
  if (config_.epoch_width > 0) {
    const int epochs = scenario.epochs() + 1;
    add(Feature::kEpoch, 0, 0.0, config_.epoch_width, UniformBins(epochs, config_.epoch_width),
        0.0);
  }
  if (config_.distance_width_m > 0)
    add(Feature::kDistance, 0, 0.0, config_.distance_width_m,
        UniformBins(scenario.trip.route_length_m, config_.distance_width_m), 0.0);
  if (config_.slack_width_s > 0) {
    add(Feature::kTimeSlack, 0, config_.slack_min_s, config_.slack_width_s,
        UniformBins(config_.slack_max_s - config_.slack_min_s, config_.slack_width_s), 0.0);
  }
  if (config_.speed_width_kmh > 0) {
    const double lo = kmh_to_mps(config_.speed_min_kmh);
    const double w = kmh_to_mps(config_.speed_width_kmh);
    const std::uint32_t bins =
        UniformBins(config_.speed_max_kmh - config_.speed_min_kmh, config_.speed_width_kmh);
    add(Feature::kGroupSpeed, 0, lo, w, bins, 0.0);
  }
  const int rule_groups = per_group_rules_ ? n : 1;
  if (config_.notch)
    for (int g = 0; g < rule_groups; ++g)
      add(Feature::kNotch, g, 0.0, 1.0,
          static_cast<std::uint32_t>(scenario.brake.notches_kPa.size()), 0.0);
  if (db_levels_.size() > 1) {
    add(Feature::kDynamicBrake, 0, 0.0, 1.0, static_cast<std::uint32_t>(db_levels_.size()), 0.0);
    axes_.back().levels = db_levels_;
  }
  if (config_.timer_width_s > 0) {
    const double cap = std::max(rp.min_hold_s, rp.air_filled_time_s);
    // floor(cap / width) + 1 bins: the last one holds "at the clamp".
    const double b = std::floor(cap / config_.timer_width_s + 1e-9) + 1.0;
    if (!(b >= 1.0 && b <= 1e6))
      throw InputError(fmt::format(
          "aggregation.timer_width_s = {}: {} timer bins (τ/σ = {} s); use a width of at least "
          "{} s",
          config_.timer_width_s, b, cap, cap / 1e6));
    const auto bins = static_cast<std::uint32_t>(b);
    for (int g = 0; g < rule_groups; ++g)
      add(Feature::kRuleTimer, g, 0.0, config_.timer_width_s, bins, cap);
  }
  // Mixed radix, last axis fastest.
  stride_.assign(axes_.size(), 1);
  size_ = 1;
  for (size_t i = axes_.size(); i-- > 0;) {
    stride_[i] = size_;
    if (size_ > std::numeric_limits<std::uint64_t>::max() / axes_[i].bins)
      throw InputError("aggregation: the table has more than 2^64 cells; use wider bins");
    size_ *= axes_[i].bins;
  }
}

// Time at the limit from each slack_step_m_ point to the route end (the train occupies
// [d, d + length] after travelling d; the binding limit is the lowest over it).
void Aggregation::BuildTimeToGoAtLimit(const Scenario& scenario) {
  const Track track(scenario.track);
  const double route = scenario.trip.route_length_m;
  const double length = scenario.train.train_length_m();
  const auto points = static_cast<size_t>(std::ceil(route / slack_step_m_)) + 1;
  time_to_go_at_limit_s_.assign(points, 0.0);
  for (size_t k = points - 1; k-- > 0;) {
    const double x = static_cast<double>(k) * slack_step_m_;
    const double step = std::min(slack_step_m_, route - x);
    const double v = std::max(0.1, track.min_speed_limit_mps(x, x + length));
    time_to_go_at_limit_s_[k] = time_to_go_at_limit_s_[k + 1] + step / v;
  }
}

double Aggregation::TimeSlack_s(const GroupState& s) const {
  if (time_to_go_at_limit_s_.empty()) return 0.0;
  const double u = std::max(0.0, s.distance_m) / slack_step_m_;
  const auto k = static_cast<size_t>(u);
  double to_go = 0.0;
  if (k + 1 < time_to_go_at_limit_s_.size()) {
    const double f = u - static_cast<double>(k);
    to_go = (1.0 - f) * time_to_go_at_limit_s_[k] + f * time_to_go_at_limit_s_[k + 1];
  }
  return (trip_time_s_ - s.time_s) - to_go;
}

std::uint32_t Aggregation::Bin(const Axis& a, const GroupState& s, const RuleState& r,
                               int epoch) const {
  auto uniform = [&](double x) -> std::uint32_t {
    const double b = std::floor((x - a.lo) / a.width + 1e-9);
    if (!(b > 0.0)) return 0;  // also NaN
    return b >= a.bins ? a.bins - 1 : static_cast<std::uint32_t>(b);
  };
  const auto gi = static_cast<size_t>(a.index);
  switch (a.feature) {
    case Feature::kEpoch:
      return uniform(epoch);
    case Feature::kDistance:
      return uniform(s.distance_m);
    case Feature::kGroupSpeed:
      return uniform(s.speed_mps[gi]);
    case Feature::kNotch:
      return r.group[gi].notch;
    case Feature::kRuleTimer: {
      const auto& g = r.group[gi];
      // Applied: only the hold τ matters; released: only the air-filled time σ.
      double x = g.notch != 0 ? std::min(s.time_s - g.notch_since_s, hold_cap_s_)
                              : std::min(s.time_s - g.last_braked_epoch_s, fill_cap_s_);
      x = std::min(x, a.cap);
      return uniform(x);
    }
    case Feature::kTimeSlack:
      return uniform(TimeSlack_s(s));
    case Feature::kDynamicBrake:
      return std::min<std::uint32_t>(s.dynamic_brake_option, a.bins - 1);
  }
  return 0;
}

std::uint64_t Aggregation::Index(const GroupState& s, const RuleState& r, int epoch) const {
  std::uint64_t cell = 0;
  for (size_t i = 0; i < axes_.size(); ++i) cell += stride_[i] * Bin(axes_[i], s, r, epoch);
  return cell;
}

void Aggregation::Bins(const GroupState& s, const RuleState& r, int epoch,
                       std::vector<std::uint32_t>& bins) const {
  bins.resize(axes_.size());
  for (size_t i = 0; i < axes_.size(); ++i) bins[i] = Bin(axes_[i], s, r, epoch);
}

std::uint64_t Aggregation::Compose(const std::vector<std::uint32_t>& bins) const {
  HHADP_CHECK(bins.size() == axes_.size(), "one bin per axis");
  std::uint64_t cell = 0;
  for (size_t i = 0; i < axes_.size(); ++i) {
    HHADP_CHECK(bins[i] < axes_[i].bins, "bin inside its axis");
    cell += stride_[i] * bins[i];
  }
  return cell;
}

std::vector<std::uint32_t> Aggregation::Decompose(std::uint64_t cell) const {
  HHADP_CHECK(cell < size_, "cell inside the table");
  std::vector<std::uint32_t> bins(axes_.size());
  for (size_t i = 0; i < axes_.size(); ++i) {
    bins[i] = static_cast<std::uint32_t>(cell / stride_[i]);
    cell %= stride_[i];
  }
  return bins;
}

nlohmann::json Aggregation::Describe(const Scenario& scenario) const {
  nlohmann::json axes = nlohmann::json::array();
  for (const auto& a : axes_) {
    nlohmann::json j;
    j["name"] = a.name();
    j["feature"] = ToString(a.feature);
    j["index"] = a.index;
    j["unit"] = a.unit();
    j["bins"] = a.bins;
    j["edges"] = a.edges_export(scenario);
    j["clamped"] = a.feature != Feature::kNotch && a.feature != Feature::kDynamicBrake;
    if (a.feature == Feature::kRuleTimer) {
      j["clamp_applied_s"] = scenario.rules.min_hold_s;
      j["clamp_released_s"] = scenario.rules.air_filled_time_s;
    }
    axes.push_back(j);
  }
  nlohmann::json out;
  out["axes"] = axes;
  out["cells"] = size_;
  out["order"] = "row-major, last axis fastest";
  out["per_group_rules"] = per_group_rules_;
  if (config_.tie_groups) out["tie_groups"] = true;  // absent: older tables stay loadable
  if (!db_levels_.empty()) {
    out["dynamic_brake_levels"] = db_levels_;
    // The choices' damper ([baselines] is outside the scenario's hash).
    const auto& gains = scenario.baselines.fence_mode_damping_Ns_per_m;
    if (!gains.empty()) out["dynamic_brake_mode_damping_Ns_per_m"] = gains;
  }
  return out;
}

std::string Aggregation::Signature(const Scenario& scenario) const {
  return Describe(scenario).dump();
}

std::string Aggregation::Summary() const {
  std::string s;
  for (const auto& a : axes_)
    s += fmt::format("{}{}({})", s.empty() ? "" : " x ", a.name(), a.bins);
  return fmt::format("{} = {} cells", s.empty() ? "(no axes)" : s, size_);
}

}  // namespace hhadp
