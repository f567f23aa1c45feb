#pragma once
// Reference integrator (MODEL.md §4): the continuous-time ODE of either train model,
// Eq (1) and (3) with the shared force law of forces.h and the exact brake-level law of
// brake_channel.h, integrated by adaptive Dormand–Prince 5(4) (boost::odeint) to a
// tight tolerance. Integration restarts exactly at every decision epoch (command
// changes) and at every brake activation (the kinks of the brake level), so the only
// error left is the controlled RK error: an independent check of the ZOH/FOH group
// discretization and of the implicit full-model scheme.
//
// State x = [l_1..l_{n−1}, v_1..v_n, s] (coupler elongations, speeds, distance of the
// lead head). Masses, delays, couplers and the initial state are taken from the model
// (parameters, not its integrator), so both integrate the same physics.
#include <vector>

#include "common/full_model.h"
#include "common/group_model.h"

namespace hhadp {

struct ReferenceOptions {
  double rel_tol = 1e-9;
  // Absolute tolerance on every component (m, m/s, m): 1e-10 m of coupler elongation is
  // 0.01 N at k = 1e8 N/m, far below the 1 kN check; speeds and distance are then held
  // by the relative tolerance (1e-9 of 20 m/s).
  double abs_tol = 1e-10;
  double initial_step_s = 1e-3;
};

// The state at one decision epoch.
struct ReferenceEpoch {
  double time_s = 0.0;
  double distance_m = 0.0;
  std::vector<double> speed_mps;  // per mass (group or vehicle)
  std::vector<double> coupler_N;  // per coupler, f = k l + d Δv
};

struct ReferenceTrip {
  std::vector<ReferenceEpoch> epochs;  // epochs[0] = initial state, epochs[k] at k·Δt
  long accepted_steps = 0;
  long rejected_steps = 0;
  long segments = 0;  // smooth pieces integrated (between epochs and activations)
};

// Integrates `schedule.size()` decision epochs from model.InitialState(); epoch k
// commands schedule[k] and has disturbance[k] (m/s² per group; empty = none).
ReferenceTrip ReferenceGroupTrip(const GroupModel& model, const std::vector<NotchAction>& schedule,
                                 const std::vector<VecN>& disturbance = {},
                                 const ReferenceOptions& options = {});
ReferenceTrip ReferenceFullTrip(const FullModel& model, const std::vector<NotchAction>& schedule,
                                const std::vector<VecN>& disturbance = {},
                                const ReferenceOptions& options = {});

}  // namespace hhadp
