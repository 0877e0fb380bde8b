#include "simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "../../components/common/config.hpp"
#include "../../components/common/link_model.hpp"
#include "../../components/sensors/mocap.hpp"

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

// Is `component` stopped at t? The intervals the components step over are the
// nodes' (StepInterval: one clamped step over a stall, 20 periods at most; the
// position node 4).
bool stalled(const std::vector<StallRequest>& stalls, const char* component, double t) {
  for (const StallRequest& s : stalls)
    if (s.component == component && t >= s.t_s && t < s.t_s + 1e-3 * s.duration_ms) return true;
  return false;
}

// The swaps due by t, in order (as quad-control's requests arrive).
void apply_swaps(const std::vector<SwapRequest>& swaps, size_t* next, double t, attitude::AttitudeController& att,
                 position::PositionController& pos) {
  while (*next < swaps.size() && swaps[*next].t_s <= t) {
    const auto& s = swaps[(*next)++];
    std::string reason;
    const bool ok = s.component == "attitude" ? att.request(s.law, "", &reason) : pos.request(s.law, "", &reason);
    if (!ok) throw std::invalid_argument("swap at t=" + std::to_string(s.t_s) + ": " + reason);
  }
}

// The same alignment by sim_time as the recorder and quad-report (fed in the
// order a recording holds the samples), so all three agree on one flight.
void configure_metrics(const Profile& p, FlightMetrics* metrics) {
  VerdictThresholds thresholds;
  thresholds.torque_authority_nm = torque_authority(p.vehicle);
  metrics->configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s), thresholds);
}

}  // namespace

Simulation::Simulation(const Profile& profile) : profile_(profile) { validate(profile_); }

SimResult Simulation::run(const std::function<void(const TickRecord&)>& on_tick, const FlightEvents& events) {
  check_stalls(events.stalls);
  const Profile& p = profile_;
  const double dt = 1.0 / p.rates.plant_hz;
  const auto every = [&](double hz) { return std::max(1L, std::lround(p.rates.plant_hz / hz)); };  // plant ticks per step
  const long att_every = every(p.rates.attitude_hz), pos_every = every(p.rates.position_hz);
  const long traj_every = every(p.rates.trajectory_hz), obs_every = every(p.rates.observer_hz);
  const long sens_every = every(p.rates.sensors_hz);
  const long ticks = std::lround(p.scenario.duration_s * p.rates.plant_hz);

  plant::Plant plant;  // as quad-plant runs it, failsafe included: the commands can stop (a stalled controller)
  plant.configure(p);
  const plant::VehicleModel& vehicle = plant.vehicle();
  sensors::SensorModel sensor;
  sensor.configure(p.sensors, p.vehicle.g, p.seed);
  observer::DisturbanceObserver dob;
  dob.configure(p.vehicle, observer::observer_params(p));
  observer::ObserverFeed feed;  // as quad-observer: the newest valid command, held without one
  feed.configure(p.vehicle, p.failsafe.cmd_timeout_ms);
  trajectory::Trajectory traj;
  traj.configure(p.scenario);
  position::PositionController pos_ctrl;
  pos_ctrl.configure(p);
  attitude::AttitudeController att_ctrl;
  att_ctrl.configure(p);
  FlightMetrics metrics;
  configure_metrics(p, &metrics);
  // estimator.kind ekf: the controllers fly on the estimator's output (IMU +
  // motion capture) instead of the full-state noise (docs/estimation.md).
  const bool use_ekf = p.estimator.kind == "ekf";
  estimator::Ekf ekf;
  sensors::MocapSensor mocap;
  estimator::EstimatorScore ekf_score;
  // The truth of the last ticks: the filter's horizon lies behind the present.
  std::vector<RigidState> truth_history(static_cast<size_t>(std::lround(p.estimator.horizon_ms * 1e-3 * p.rates.plant_hz)) + 2);
  if (use_ekf) {
    ekf.configure(p.estimator, p.vehicle.g);
    ekf.reset(vehicle.state(), 0.0);
    mocap.configure(p.estimator, p.seed);
    ekf_score.configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s));
  }

  // Modelled actuator-path latency: a delay line of whole plant ticks.
  const long delay_ticks = std::lround(p.controller.latency_ms * 1e-3 * p.rates.plant_hz);
  struct Command { attitude::AttitudeOutput out; bool fresh = false; };  // fresh: computed on that tick
  std::vector<Command> delay_line(static_cast<size_t>(delay_ticks + 1));
  attitude::AttitudeOutput idle;  // motors off until the first command
  for (auto& d : delay_line) d.out = idle;

  // The vehicle-ground link (docs/hosts-and-links.md#the-link-in-quadsim): position and trajectory fly on
  // the ground side, the rest on the vehicle. Off (the default), every sample
  // is there on the tick it was made, as before.
  GroundLink link;
  link.configure(p, events.links);
  size_t next_link_change = 0;

  const auto stalled = [&](const char* component, double t) { return sim::stalled(events.stalls, component, t); };
  StepInterval obs_interval(dt * obs_every, 20.0), pos_interval(dt * pos_every, 4.0), att_interval(dt * att_every, 20.0);
  // phased runs only on a fresh sample too: a stalled input stops the loops after it, as with input.
  const bool input_triggered = p.runtime.trigger != "timer";

  TickRecord rec;
  rec.command = idle;
  attitude::AttitudeOutput latest = idle;
  size_t next_swap = 0;
  const auto wall_start = std::chrono::steady_clock::now();
  for (long k = 0; k < ticks; ++k) {
    const double t = k * dt;
    rec.t = t;
    const RigidState truth = vehicle.state();
    const plant::EnvironmentSample env = plant.environment(t);

    rec.fresh_measurement = k % sens_every == 0 && !stalled("sensors", t);
    // Input-triggered, the observer and the attitude controller run on each measurement.
    const bool measured = !input_triggered || rec.fresh_measurement;
    rec.fresh_estimate = k % obs_every == 0 && measured && !stalled("observer", t);
    rec.fresh_reference = k % traj_every == 0 && !stalled("trajectory", t);
    rec.fresh_setpoint = k % pos_every == 0 && !stalled("position", t);
    bool fresh_command = k % att_every == 0 && measured && !stalled("attitude", t);
    if (rec.fresh_measurement) rec.measured = sensor.sample(vehicle.state(), vehicle.acceleration(), dt * sens_every);
    if (use_ekf) {
      truth_history[k % truth_history.size()] = truth;
      mocap.step(t, truth);
      sensors::MocapSample ms;
      while (mocap.deliver(t, &ms)) ekf.mocap({ms.t_s, ms.position, ms.yaw_rad});
      if (rec.fresh_measurement) {
        ekf.imu({t, rec.measured.gyro, rec.measured.accel});
        rec.measured.state = ekf.output();
        ekf_score.add_output(t, rec.measured.state, truth);
        const long kh = std::lround(ekf.horizon_time() * p.rates.plant_hz);
        if (k % 10 == 0 && ekf.running() && k - kh < static_cast<long>(truth_history.size()))
          ekf_score.add_horizon(t, ekf, truth_history[kh % truth_history.size()], rec.measured.gyro_bias, rec.measured.accel_bias);
      }
    }
    if (rec.fresh_estimate) {
      feed.tick(dob, obs_interval, rec.measured.state, t);
      rec.disturbance_hat = dob.estimate();
    }
    link.apply_changes(events.links, &next_link_change, t);
    link.to_ground(t, rec);
    if (rec.fresh_reference) rec.reference = traj.sample(link.ground_time(t));
    apply_swaps(events.swaps, &next_swap, t, att_ctrl, pos_ctrl);
    if (rec.fresh_setpoint && link.ground_has_inputs()) {
      const double t_ground = link.ground_time(t);
      position::PositionInput pin{link.ground_measured(rec), rec.reference, link.ground_estimate(rec).head<3>(), t_ground};
      rec.setpoint = pos_ctrl.step(pin, pos_interval.next(t_ground));
      rec.setpoint_time = t_ground;
      link.setpoint_sent(t, rec.setpoint, rec.setpoint_time);
    }
    const GroundLink::Setpoint& sp = link.vehicle_setpoint(t, rec);
    fresh_command = fresh_command && link.vehicle_has_setpoint();
    if (fresh_command) {
      attitude::AttitudeInput ain;
      ain.measured = rec.measured.state;
      ain.setpoint = {sp.out.attitude, sp.out.rate, sp.out.acceleration, sp.out.thrust_u1, sp.time};
      ain.disturbance_hat = rec.disturbance_hat.tail<3>();
      ain.sigma_bar = sigma_bar_of(rec.command.mix.rotor_speed);
      ain.sim_time = t;
      latest = att_ctrl.step(ain, att_interval.next(t));
    }
    // The command computed delay_ticks ago reaches the plant now; the plant
    // applies it, or its failsafe when the commands have stopped (as quad-plant).
    delay_line[k % delay_line.size()] = {latest, fresh_command};
    const Command& arriving = delay_line[(k + 1) % delay_line.size()];
    rec.command = arriving.out;
    plant.command(t, dt, arriving.fresh, rec.command.mix.rotor_speed);
    // What the observer knows was applied: the commands it sees (as quad-observer).
    if (arriving.fresh) feed.offer(t, rec.command.mix.rotor_speed, rec.command.mix.achieved);
    rec.truth = plant.truth(env);  // the state before this tick's step, the command's rotor speeds and mode

    if (rec.fresh_reference) metrics.on_reference(rec.reference);
    if (rec.fresh_setpoint) metrics.on_setpoint(rec.setpoint_time, rec.setpoint.attitude, rec.setpoint.rate);
    metrics.on_command(rec.command.mix.achieved, rec.command.mix.saturated);
    if (t > 0.0) metrics.on_true_state(t, truth.position, truth.attitude, env.lumped);
    if (rec.fresh_estimate) metrics.on_estimate(t, rec.disturbance_hat);
    if (on_tick) on_tick(rec);

    plant.advance(t, dt);
    if (!vehicle.state().position.allFinite() || vehicle.state().position.norm() > 1e4) {
      metrics.on_true_state(t + dt, Vector3::Constant(NAN), Vector3::Constant(NAN), env.lumped);
      break;  // diverged: stop integrating garbage
    }
  }
  SimResult out;
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  out.sim_time_s = p.scenario.duration_s;
  out.realtime_factor = out.sim_time_s / std::max(out.wall_time_s, 1e-9);
  out.metrics = metrics.summary();
  out.link_active = link.active();
  out.link_sent = link.sent();
  out.link_lost = link.lost();
  out.ground_clock_s = link.ground_time(out.sim_time_s);
  if (use_ekf) out.estimator = ekf_score.summary(ekf.counters());
  return out;
}

}  // namespace quad::sim
