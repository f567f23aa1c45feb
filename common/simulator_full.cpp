// Trips on the 220-vehicle model, driven by a group-level policy through
// FullModel::GroupView (what the policy would see on a real train).
#include "common/full_model.h"
#include "common/simulator.h"
#include "common/trip_runner.h"

namespace hhadp {
namespace {

class FullSim {
 public:
  explicit FullSim(const FullModel& m) : m_(m) {}
  const char* name() const { return "full"; }
  FullState Initial() const { return m_.InitialState(); }
  StepOutcome Step(const FullState& s, const NotchAction& a, const VecN& w, FullState& next,
                   TripSummary*) const {
    return m_.Step(s, a, w, next);
  }
  GroupState View(const FullState& s) const { return m_.GroupView(s); }
  void Expose(const FullState& s, DecisionContext& ctx) const {
    ctx.full_model = &m_;
    ctx.full_state = &s;
  }
  void Record(const FullState& s, EpochRecord& rec) const {
    const GroupState g = m_.GroupView(s);
    const auto& sc = m_.scenario();
    for (int k = 0; k < m_.groups(); ++k) {
      double braked = 0.0;
      for (int c = 0; c < m_.brake_channels(); ++c)
        if (m_.group_of(m_.braked_vehicle(c)) == k)
          braked += m_.vehicle(m_.braked_vehicle(c)).braked_mass_kg;
      rec.air_brake_N.push_back(
          AirBrakeForce_N(sc.brake, braked, g.speed_mps[k], g.brake[k].level));
      rec.rheostatic_N.push_back(g.dynamic_brake_N[k]);
    }
    rec.coupler_N = m_.CouplerForces_N(s);
  }

 private:
  const FullModel& m_;
};

}  // namespace

TripSummary RunTripFull(const FullModel& full, const GroupModel& group_view_model, Policy& policy,
                        const TripOptions& options) {
  FullSim sim(full);
  return detail::RunTripLoop(sim, group_view_model, policy, options);
}

}  // namespace hhadp
