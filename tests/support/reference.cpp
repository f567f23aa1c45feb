#include "tests/support/reference.h"

#include <algorithm>
#include <cmath>

#include <boost/numeric/odeint.hpp>

#include "common/error.h"
#include "common/forces.h"

namespace hhadp {
namespace {

using State = std::vector<double>;

// A chain of mass points joined by Kelvin–Voigt couplers: the group model (4 masses)
// and the full model (220) alike.
struct Chain {
  const TrainParams* train = nullptr;
  const BrakeParams* brake = nullptr;
  const Track* track = nullptr;
  double train_length_m = 0.0;
  std::vector<MassProperties> mass;
  std::vector<int> group;    // per mass
  std::vector<int> channel;  // per mass: its brake channel, −1 if unbraked
  std::vector<double> stiffness_N_per_m, damping_Ns_per_m;  // per coupler
  std::vector<int> channel_group;
  std::vector<double> channel_delay_s;
  std::vector<double> notch_coefficient;
  int size() const { return static_cast<int>(mass.size()); }
};

// Brake channels at the start of a smooth segment; their levels at t follow the exact
// law BrakeChannel::level_after(t − t0) (no activation inside a segment).
struct Segment {
  double t0_s = 0.0;
  std::vector<BrakeChannel> channel;
  VecN w;
};

// Eq (1), (3): dl_i/dt = v_i − v_{i+1}; m_i dv_i/dt = u_i + f_{i−1} − f_i; ds/dt = v_1.
class ChainOde {
 public:
  ChainOde(const Chain& chain, const Segment& segment)
      : c_(chain), seg_(segment), level_(segment.channel.size()) {}

  void operator()(const State& x, State& dxdt, double t) {
    const int n = c_.size();
    const auto& bp = *c_.brake;
    for (size_t k = 0; k < level_.size(); ++k)
      level_[k] = seg_.channel[k].level_after(t - seg_.t0_s, bp.apply_time_constant_s,
                                              bp.release_time_constant_s);
    const double* l = x.data();
    const double* v = x.data() + (n - 1);
    double head = c_.train_length_m + x[2 * n - 1];
    double ahead_N = 0.0;  // force of the coupler in front of mass i
    for (int i = 0; i < n; ++i) {
      const MassProperties& m = c_.mass[i];
      if (i > 0) head = c_.train_length_m + x[2 * n - 1] - m.head_offset_m - stretch_(l, i);
      const int ch = c_.channel[i];
      const double u =
          ExternalForce_N(*c_.train, bp, *c_.track, m, v[i], head - m.length_m, head,
                          ch >= 0 ? level_[ch] : 0.0, seg_.w(c_.group[i]), m.rheostatic_N);
      double behind_N = 0.0;
      if (i + 1 < n) {
        behind_N = c_.stiffness_N_per_m[i] * l[i] + c_.damping_Ns_per_m[i] * (v[i] - v[i + 1]);
        dxdt[i] = v[i] - v[i + 1];
      }
      dxdt[n - 1 + i] = (u + ahead_N - behind_N) / m.mass_kg;
      ahead_N = behind_N;
    }
    dxdt[2 * n - 1] = v[0];
  }

 private:
  // Σ_{c<i} l_c, accumulated as i increases within one evaluation.
  double stretch_(const double* l, int i) {
    if (i == 1) stretch_sum_ = 0.0;
    stretch_sum_ += l[i - 1];
    return stretch_sum_;
  }
  const Chain& c_;
  const Segment& seg_;
  std::vector<double> level_;
  double stretch_sum_ = 0.0;
};

ReferenceEpoch Sample(const Chain& c, const State& x, double t_s) {
  const int n = c.size();
  ReferenceEpoch e;
  e.time_s = t_s;
  e.distance_m = x[2 * n - 1];
  e.speed_mps.assign(x.begin() + (n - 1), x.begin() + (2 * n - 1));
  for (int i = 0; i + 1 < n; ++i)
    e.coupler_N.push_back(c.stiffness_N_per_m[i] * x[i] +
                          c.damping_Ns_per_m[i] * (e.speed_mps[i] - e.speed_mps[i + 1]));
  return e;
}

// Adaptive Dormand–Prince from t0 to exactly t1; dt_s carries the step size across calls.
template <class Stepper>
void IntegrateSegment(Stepper& stepper, ChainOde ode, State& x, double t0_s, double t1_s,
                      double& dt_s, ReferenceTrip& trip) {
  namespace odeint = boost::numeric::odeint;
  State dxdt(x.size());
  ode(x, dxdt, t0_s);
  double t = t0_s;
  while (t1_s - t > 1e-12) {
    const double wanted = dt_s;
    double step = std::min(dt_s, t1_s - t);
    const bool clamped = step < wanted;
    if (stepper.try_step(std::ref(ode), x, dxdt, t, step) == odeint::success) {
      ++trip.accepted_steps;
      dt_s = clamped ? std::max(wanted, step) : step;
    } else {
      ++trip.rejected_steps;
      dt_s = step;
    }
  }
  ++trip.segments;
}

ReferenceTrip Run(const Chain& c, State x, std::vector<BrakeChannel> channels,
                  std::array<std::uint8_t, kMaxGroups> commanded,
                  const std::vector<NotchAction>& schedule, const std::vector<VecN>& disturbance,
                  double decision_step_s, int groups, const ReferenceOptions& opt) {
  namespace odeint = boost::numeric::odeint;
  HHADP_CHECK(disturbance.empty() || disturbance.size() == schedule.size(),
              "one disturbance per epoch");
  auto stepper =
      odeint::make_controlled(opt.abs_tol, opt.rel_tol, odeint::runge_kutta_dopri5<State>());
  const auto& bp = *c.brake;
  ReferenceTrip trip;
  trip.epochs.push_back(Sample(c, x, 0.0));
  double dt_s = opt.initial_step_s;
  Segment seg;
  for (size_t e = 0; e < schedule.size(); ++e) {
    const double t0 = static_cast<double>(e) * decision_step_s;
    const double t_end = t0 + decision_step_s;
    for (size_t k = 0; k < channels.size(); ++k) {
      const int g = c.channel_group[k];
      const std::uint8_t notch = schedule[e].notch[g];
      if (notch != commanded[g])
        channels[k].command(t0, c.channel_delay_s[k], c.notch_coefficient[notch]);
    }
    for (int g = 0; g < groups; ++g) commanded[g] = schedule[e].notch[g];
    seg.w = disturbance.empty() ? VecN::Zero(groups) : disturbance[e];
    double cur = t0;
    while (t_end - cur > 1e-12) {
      double seg_end = t_end;
      for (auto& ch : channels) {
        ch.activate_due(cur);
        seg_end = std::min(seg_end, ch.next_activation_s());
      }
      seg.t0_s = cur;
      seg.channel = channels;
      IntegrateSegment(stepper, ChainOde(c, seg), x, cur, seg_end, dt_s, trip);
      for (auto& ch : channels)
        ch.level =
            ch.level_after(seg_end - cur, bp.apply_time_constant_s, bp.release_time_constant_s);
      cur = seg_end;
    }
    trip.epochs.push_back(Sample(c, x, t_end));
  }
  return trip;
}

}  // namespace

ReferenceTrip ReferenceGroupTrip(const GroupModel& model, const std::vector<NotchAction>& schedule,
                                 const std::vector<VecN>& disturbance,
                                 const ReferenceOptions& options) {
  const Scenario& sc = model.scenario();
  const int n = model.groups();
  Chain c;
  c.train = &sc.train;
  c.brake = &sc.brake;
  c.track = &model.track();
  c.train_length_m = sc.train.train_length_m();
  for (int g = 0; g < n; ++g) {
    c.mass.push_back(model.mass(g));
    c.group.push_back(g);
    c.channel.push_back(g);
    c.channel_group.push_back(g);
    c.channel_delay_s.push_back(model.brake_delay_s(g));
  }
  c.stiffness_N_per_m.assign(n - 1, sc.train.coupler_stiffness_N_per_m);
  c.damping_Ns_per_m.assign(n - 1, sc.train.coupler_damping_Ns_per_m);
  for (double kPa : sc.brake.notches_kPa)
    c.notch_coefficient.push_back(sc.brake.service_coefficient(kPa));

  const GroupState s0 = model.InitialState();
  State x(2 * n);
  for (int i = 0; i + 1 < n; ++i) x[i] = s0.elongation_m[i];
  for (int g = 0; g < n; ++g) x[n - 1 + g] = s0.speed_mps[g];
  x[2 * n - 1] = s0.distance_m;
  std::vector<BrakeChannel> channels(s0.brake.begin(), s0.brake.begin() + n);
  return Run(c, x, channels, s0.commanded_notch, schedule, disturbance, model.decision_step_s(), n,
             options);
}

ReferenceTrip ReferenceFullTrip(const FullModel& model, const std::vector<NotchAction>& schedule,
                                const std::vector<VecN>& disturbance,
                                const ReferenceOptions& options) {
  const Scenario& sc = model.scenario();
  const int n = model.vehicles();
  Chain c;
  c.train = &sc.train;
  c.brake = &sc.brake;
  c.track = &model.track();
  c.train_length_m = model.train_length_m();
  c.channel.assign(n, -1);
  for (int i = 0; i < n; ++i) {
    c.mass.push_back(model.vehicle(i));
    c.group.push_back(model.group_of(i));
  }
  for (int k = 0; k < model.brake_channels(); ++k) {
    c.channel[model.braked_vehicle(k)] = k;
    c.channel_group.push_back(model.group_of(model.braked_vehicle(k)));
    c.channel_delay_s.push_back(model.brake_delay_s(k));
  }
  for (int i = 0; i + 1 < n; ++i) {
    c.stiffness_N_per_m.push_back(model.coupler_stiffness_N_per_m(i));
    c.damping_Ns_per_m.push_back(model.coupler_damping_Ns_per_m(i));
  }
  for (size_t k = 0; k < sc.brake.notches_kPa.size(); ++k)
    c.notch_coefficient.push_back(model.notch_coefficient(static_cast<int>(k)));

  const FullState s0 = model.InitialState();
  State x(2 * n);
  std::copy(s0.elongation_m.begin(), s0.elongation_m.end(), x.begin());
  std::copy(s0.speed_mps.begin(), s0.speed_mps.end(), x.begin() + (n - 1));
  x[2 * n - 1] = s0.distance_m;
  return Run(c, x, s0.brake, s0.commanded_notch, schedule, disturbance, model.decision_step_s(),
             model.groups(), options);
}

}  // namespace hhadp
