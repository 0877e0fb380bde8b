#include "simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "../../components/common/config.hpp"
#include "../../components/common/link_model.hpp"

namespace quad::sim {

namespace {

// quadsim's vehicle-ground link (docs/hosts-and-links.md#the-link-in-quadsim): measured_state and
// disturbance_estimate go down to the ground side (position controller,
// trajectory), attitude_setpoint comes back up, each through its own
// LinkChannel. The ground's clock is the sim time of the newest measurement it
// has, as the nodes' is. Inactive (no link.* set), every sample is there on
// the tick it was made: the figures stay those of a run without the link.
class GroundLink {
 public:
  struct Setpoint {
    position::PositionOutput out;
    double time = 0.0;  // sim time the position controller stamped [s]
  };
  // changes: the link's changes in flight (a link that starts clean but
  // changes is active from the start, with a capacity for its worst setting).
  void configure(const Profile& p, const std::vector<LinkChange>& changes) {
    active_ = p.link.active() || !changes.empty();
    if (!active_) return;
    double in_flight_s = (p.link.delay_ms + p.link.jitter_ms) * 1e-3;
    for (const LinkChange& c : changes) in_flight_s = std::max(in_flight_s, (c.link.delay_ms + c.link.jitter_ms) * 1e-3);
    const auto capacity = [&](double hz) { return static_cast<size_t>(std::ceil(in_flight_s * hz)) + 4; };
    meas_.configure(p.link, capacity(p.rates.sensors_hz), p.seed * 7 + 1);
    est_.configure(p.link, capacity(p.rates.observer_hz), p.seed * 7 + 2);
    sp_.configure(p.link, capacity(p.rates.position_hz), p.seed * 7 + 3);
  }
  bool active() const { return active_; }
  // The changes due by t, in order.
  void apply_changes(const std::vector<LinkChange>& changes, size_t* next, double t) {
    while (*next < changes.size() && changes[*next].t_s <= t) {
      const LinkParams& l = changes[(*next)++].link;
      meas_.set_params(l);
      est_.set_params(l);
      sp_.set_params(l);
    }
  }
  // This tick's vehicle-side samples go out; what has arrived is taken in.
  void to_ground(double t, const TickRecord& rec) {
    if (!active_) return;
    if (rec.fresh_measurement) meas_.send(t, {rec.measured.state, t});
    if (rec.fresh_estimate) est_.send(t, {rec.disturbance_hat, t});
    has_meas_ |= meas_.receive(t, &ground_meas_);
    has_est_ |= est_.receive(t, &ground_est_);
  }
  bool ground_has_inputs() const { return !active_ || (has_meas_ && has_est_); }
  double ground_time(double t) const { return active_ ? ground_meas_.time : t; }
  const RigidState& ground_measured(const TickRecord& rec) const { return active_ ? ground_meas_.value : rec.measured.state; }
  const Vector6& ground_estimate(const TickRecord& rec) const { return active_ ? ground_est_.value : rec.disturbance_hat; }
  void setpoint_sent(double t, const position::PositionOutput& out, double time) {
    if (active_) sp_.send(t, {out, time});
  }
  // The setpoint the attitude controller has on the vehicle at t.
  const Setpoint& vehicle_setpoint(double t, const TickRecord& rec) {
    if (!active_) {
      vehicle_sp_ = {rec.setpoint, rec.setpoint_time};
    } else {
      has_sp_ |= sp_.receive(t, &vehicle_sp_);
    }
    return vehicle_sp_;
  }
  // The attitude controller steps once it has a setpoint, as the node does.
  bool vehicle_has_setpoint() const { return !active_ || has_sp_; }
  uint64_t sent() const { return meas_.sent() + est_.sent() + sp_.sent(); }
  uint64_t lost() const { return meas_.lost() + est_.lost() + sp_.lost(); }

 private:
  template <typename T> struct Stamped {
    T value{};
    double time = 0.0;
  };
  bool active_ = false, has_meas_ = false, has_est_ = false, has_sp_ = false;
  LinkChannel<Stamped<RigidState>> meas_;
  LinkChannel<Stamped<Vector6>> est_;
  LinkChannel<Setpoint> sp_;
  Stamped<RigidState> ground_meas_;
  Stamped<Vector6> ground_est_;
  Setpoint vehicle_sp_;
};

void check_stalls(const std::vector<StallRequest>& stalls) {
  for (const StallRequest& s : stalls) {
    if (!is_stallable(s.component)) throw std::invalid_argument("stall: no component '" + s.component + "'");
    if (!(s.duration_ms >= 0.0) || !std::isfinite(s.t_s)) throw std::invalid_argument("stall: bad time or duration");
  }
}

// Every stage's events of this tick, into the run's list (the first kMaxEvents).
void drain_events(Stages& s, std::vector<SimEvent>* out) {
  const auto take = [out](const StageEvent& e) {
    if (!e.notice && out->size() < SimResult::kMaxEvents) out->push_back({e.sim_time, e.text});
  };
  for (EventOutbox* box : {&s.plant.events(), &s.estimator.events(), &s.observer.events(), &s.position.events(), &s.attitude.events()})
    box->drain(take);
}

// Which components produce a sample on plant tick k: their rates, their
// stalls (a stalled component stops, as a stopped process; docs/quadsim.md),
// and runtime.trigger (input-triggered, the observer and the attitude
// controller run on each measurement).
class Schedule {
 public:
  Schedule(const Profile& p, const std::vector<StallRequest>& stalls) : stalls_(stalls) {
    const auto every = [&](double hz) { return std::max(1L, std::lround(p.rates.plant_hz / hz)); };
    sensors_ = every(p.rates.sensors_hz), observer_ = every(p.rates.observer_hz);
    trajectory_ = every(p.rates.trajectory_hz), position_ = every(p.rates.position_hz);
    attitude_ = every(p.rates.attitude_hz);
    input_triggered_ = p.runtime.trigger != "timer";  // phased too: a stalled input stops the loops after it
  }
  void plan(long k, double t, TickRecord* rec, bool* command) const {
    rec->fresh_measurement = due(k, sensors_, "sensors", t);
    const bool measured = !input_triggered_ || rec->fresh_measurement;
    rec->fresh_estimate = measured && due(k, observer_, "observer", t);
    rec->fresh_reference = due(k, trajectory_, "trajectory", t);
    rec->fresh_setpoint = due(k, position_, "position", t);
    *command = measured && due(k, attitude_, "attitude", t);
  }

 private:
  bool due(long k, long every, const char* component, double t) const {
    if (k % every != 0) return false;
    for (const StallRequest& s : stalls_)
      if (s.component == component && t >= s.t_s && t < s.t_s + 1e-3 * s.duration_ms) return false;
    return true;
  }
  const std::vector<StallRequest>& stalls_;
  long sensors_ = 1, observer_ = 1, trajectory_ = 1, position_ = 1, attitude_ = 1;
  bool input_triggered_ = true;
};

// Modelled actuator-path latency (controller.latency_ms): a delay line of whole plant ticks.
class DelayLine {
 public:
  struct Command {
    attitude::AttitudeOutput out;  // motors off until the first command
    bool fresh = false;            // computed on that tick
  };
  explicit DelayLine(const Profile& p)
      : line_(static_cast<size_t>(std::lround(p.controller.latency_ms * 1e-3 * p.rates.plant_hz) + 1)) {}
  // This tick's command goes in; the one computed the latency ago comes out.
  const Command& pass(long k, const attitude::AttitudeOutput& out, bool fresh) {
    line_[static_cast<size_t>(k) % line_.size()] = {out, fresh};
    return line_[static_cast<size_t>(k + 1) % line_.size()];
  }

 private:
  std::vector<Command> line_;
};

// estimator.kind ekf: how the estimate follows the truth, at the output and
// at the filter's horizon (which lies behind the present: the truth of the
// last ticks is kept).
class EstimatorScoring {
 public:
  explicit EstimatorScoring(const Profile& p)
      : active_(p.estimator.kind == "ekf"), plant_hz_(p.rates.plant_hz),
        history_(static_cast<size_t>(std::lround(p.estimator.horizon_ms * 1e-3 * p.rates.plant_hz)) + 2) {
    score_.configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s));
  }
  void truth(long k, const RigidState& s) {
    if (active_) history_[static_cast<size_t>(k) % history_.size()] = s;
  }
  void output(long k, double t, const estimator::Ekf& ekf, const sensors::Measurement& m, const RigidState& truth) {
    score_.add_output(t, m.state, truth);
    const long kh = std::lround(ekf.horizon_time() * plant_hz_);
    if (k % 10 == 0 && ekf.running() && k - kh < static_cast<long>(history_.size()))
      score_.add_horizon(t, ekf, history_[static_cast<size_t>(kh) % history_.size()], m.gyro_bias, m.accel_bias);
  }
  bool active() const { return active_; }
  estimator::EstimatorSummary summary(const estimator::Ekf& ekf) const { return score_.summary(ekf.counters()); }

 private:
  bool active_;
  double plant_hz_;
  std::vector<RigidState> history_;
  estimator::EstimatorScore score_;
};

// The swaps due by t, in order (as quad-control's requests arrive).
void apply_swaps(const std::vector<SwapRequest>& swaps, size_t* next, double t, Stages& s) {
  while (*next < swaps.size() && swaps[*next].t_s <= t) {
    const auto& sw = swaps[(*next)++];
    std::string reason;
    const bool ok = sw.component == "attitude" ? s.attitude.controller().request(sw.law, "", &reason)
                                               : s.position.controller().request(sw.law, "", &reason);
    if (!ok) throw std::invalid_argument("swap at t=" + std::to_string(sw.t_s) + ": " + reason);
  }
}

// The same alignment by sim_time as the recorder and quad-report (fed in the
// order a recording holds the samples), so all three agree on one flight.
void configure_metrics(const Profile& p, FlightMetrics* metrics) {
  VerdictThresholds thresholds;
  thresholds.torque_authority_nm = torque_authority(p.vehicle);
  metrics->configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s), thresholds);
}

// The sensors' sample of the truth, and with the estimator its output: a
// measurement only when the estimator publishes one (as quad-estimator; here
// it always does: it starts at rest at t = 0 and its samples are finite).
void measure(Stages& s, EstimatorScoring& scoring, long k, double t, const RigidState& truth, TickRecord* rec) {
  const RigidState last = rec->measured.state;
  rec->measured = s.sensors.step(t, truth, s.plant.plant().vehicle().acceleration());
  if (!s.sensors.estimated()) return;
  sensors::MocapSample pose;
  while (s.sensors.next_pose(t, &pose)) s.estimator.pose(t, {pose.t_s, pose.position, pose.yaw_rad});
  rec->fresh_measurement = s.estimator.imu(t, {t, rec->measured.gyro, rec->measured.accel});
  rec->measured.state = rec->fresh_measurement ? s.estimator.output() : last;
  if (rec->fresh_measurement) scoring.output(k, t, s.estimator.ekf(), rec->measured, truth);
}

// The position controller on the ground side of the link, on the newest
// reference; its setpoint goes up the link.
void fly_position(Stages& s, GroundLink& link, double t, TickRecord* rec) {
  if (!rec->fresh_setpoint || !link.ground_has_inputs()) return;
  const double t_ground = link.ground_time(t);
  s.position.offer_reference(t_ground, rec->reference);
  rec->setpoint = s.position.step(t_ground, link.ground_measured(*rec), link.ground_estimate(*rec).head<3>());
  rec->setpoint_time = t_ground;
  link.setpoint_sent(t, rec->setpoint, rec->setpoint_time);
}

// The attitude controller on the vehicle, once a setpoint has come up the link.
bool fly_attitude(Stages& s, GroundLink& link, double t, bool due, TickRecord* rec, double* last_setpoint_time) {
  const GroundLink::Setpoint& sp = link.vehicle_setpoint(t, *rec);
  if (!due || !link.vehicle_has_setpoint()) return false;
  const bool sp_fresh = sp.time != *last_setpoint_time;
  *last_setpoint_time = sp.time;
  s.attitude.step(t, rec->measured.state, {sp.out.attitude, sp.out.rate, sp.out.acceleration, sp.out.thrust_u1, sp.time},
                  sp_fresh, rec->disturbance_hat.tail<3>());
  return true;
}

// What the flight metrics see of one tick, in the order a recording holds it.
void score_tick(FlightMetrics& metrics, const TickRecord& rec, const RigidState& truth, const plant::EnvironmentSample& env) {
  if (rec.fresh_reference) metrics.on_reference(rec.reference);
  if (rec.fresh_setpoint) metrics.on_setpoint(rec.setpoint_time, rec.setpoint.attitude, rec.setpoint.rate);
  metrics.on_command(rec.command.mix.achieved, rec.command.mix.saturated);
  if (rec.t > 0.0) metrics.on_true_state(rec.t, truth.position, truth.attitude, env.lumped);
  if (rec.fresh_estimate) metrics.on_estimate(rec.t, rec.disturbance_hat);
}

}  // namespace

Simulation::Simulation(const Profile& profile) : profile_(profile) { validate(profile_); }

SimResult Simulation::run(const std::function<void(const TickRecord&)>& on_tick, const FlightEvents& events) {
  check_stalls(events.stalls);
  const Profile& p = profile_;
  const double dt = 1.0 / p.rates.plant_hz;
  const long ticks = std::lround(p.scenario.duration_s * p.rates.plant_hz);
  Stages s(p);
  const plant::VehicleModel& vehicle = s.plant.plant().vehicle();
  const Schedule schedule(p, events.stalls);
  DelayLine delay(p);
  EstimatorScoring scoring(p);
  GroundLink link;  // position and trajectory fly on the ground side, the rest on the vehicle
  link.configure(p, events.links);
  FlightMetrics metrics;
  configure_metrics(p, &metrics);
  SimResult out;
  TickRecord rec;
  size_t next_swap = 0, next_link_change = 0;
  double last_setpoint_time = -1.0;
  const auto wall_start = std::chrono::steady_clock::now();
  for (long k = 0; k < ticks; ++k) {
    const double t = rec.t = k * dt;
    const RigidState truth = vehicle.state();
    const plant::EnvironmentSample env = s.plant.environment(t);
    bool command_due = false;
    schedule.plan(k, t, &rec, &command_due);
    scoring.truth(k, truth);
    if (rec.fresh_measurement) measure(s, scoring, k, t, truth, &rec);
    if (rec.fresh_estimate) rec.disturbance_hat = s.observer.step(t, rec.measured.state);
    link.apply_changes(events.links, &next_link_change, t);
    link.to_ground(t, rec);
    if (events.hold_at_s >= 0.0 && t >= events.hold_at_s && !s.trajectory.held()) {
      s.trajectory.hold(link.ground_time(t));
      char text[96];
      const Vector3& at = s.trajectory.step(link.ground_time(t)).position;
      std::snprintf(text, sizeof text, "trajectory: holding at (%.2f, %.2f, %.2f) m (separation failsafe)", at.x(), at.y(), at.z());
      if (out.events.size() < SimResult::kMaxEvents) out.events.push_back({t, text});
    }
    if (rec.fresh_reference) rec.reference = s.trajectory.step(link.ground_time(t));
    apply_swaps(events.swaps, &next_swap, t, s);
    fly_position(s, link, t, &rec);
    const bool fresh_command = fly_attitude(s, link, t, command_due, &rec, &last_setpoint_time);
    const DelayLine::Command& arriving = delay.pass(k, s.attitude.output(), fresh_command);
    rec.command = arriving.out;  // the plant applies it, or its failsafe when the commands have stopped
    rec.command_arrived = arriving.fresh;
    s.plant.command(t, arriving.fresh, rec.command.mix.rotor_speed, "attitude");
    if (arriving.fresh) s.observer.offer_command(t, rec.command.mix.rotor_speed, rec.command.mix.achieved);
    rec.truth = s.plant.truth(env);  // the state before this tick's step, the command's rotor speeds and mode
    score_tick(metrics, rec, truth, env);
    drain_events(s, &out.events);
    if (on_tick) on_tick(rec);
    s.plant.advance(env);
    if (!vehicle.state().position.allFinite() || vehicle.state().position.norm() > 1e4) {
      metrics.on_true_state(t + dt, Vector3::Constant(NAN), Vector3::Constant(NAN), env.lumped);
      break;  // diverged: stop integrating garbage
    }
  }
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  out.sim_time_s = p.scenario.duration_s;
  out.realtime_factor = out.sim_time_s / std::max(out.wall_time_s, 1e-9);
  out.metrics = metrics.summary();
  out.link_active = link.active();
  out.link_sent = link.sent();
  out.link_lost = link.lost();
  out.ground_clock_s = link.ground_time(out.sim_time_s);
  if (scoring.active()) out.estimator = scoring.summary(s.estimator.ekf());
  return out;
}

}  // namespace quad::sim
