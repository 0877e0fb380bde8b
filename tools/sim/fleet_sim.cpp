#include "fleet_sim.hpp"

#include <chrono>
#include <cmath>

namespace quad::sim {

namespace {

// The separation failsafe over the fleet's tracks, at fleet.monitor_hz as
// quad-fleet checks it (at most the tracks' 100 Hz): the first check that
// holds a vehicle without a hold yet. Before it every track is what it would
// be with that hold (the hold changes a vehicle only from then on). Returns
// false when none does.
bool first_new_hold(const Profile& fp, const std::vector<std::vector<Vector3>>& tracks, const std::vector<double>& times,
                    const std::vector<FlightEvents>& events, double* at_s, std::vector<size_t>* vehicles) {
  const size_t n = tracks.size();
  size_t samples = times.size();
  for (const auto& t : tracks) samples = std::min(samples, t.size());
  const long stride = std::max(1L, std::lround(kFleetSampleHz / fp.fleet.monitor_hz));
  fleet::SeparationFailsafe failsafe(fp.fleet.vehicles, fp.fleet);
  std::vector<size_t> hold;
  for (size_t k = 0; k < samples; k += static_cast<size_t>(stride)) {
    for (size_t i = 0; i < n; ++i) failsafe.set_position(i, tracks[i][k]);
    failsafe.check(times[k], &hold);
    vehicles->clear();
    for (size_t i : hold)
      if (events[i].hold_at_s < 0.0) vehicles->push_back(i);
    if (!vehicles->empty()) {
      *at_s = times[k];
      return true;
    }
  }
  return false;
}

}  // namespace

FleetResult run_fleet(const Profile& fp, int threads, const std::atomic<bool>& stop,
                      const std::function<void(const BatchProgress&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const size_t n = fp.fleet.vehicles.size();
  FleetResult out;
  for (size_t i = 0; i < n; ++i) out.profiles.push_back(fleet::vehicle_profile(fp, i));
  out.results.resize(n);
  // Positions at kFleetSampleHz of sim time (every vehicle's plant ticks on the same clock from t = 0).
  const long every = std::max(1L, std::lround(fp.rates.plant_hz / kFleetSampleHz));
  std::vector<std::vector<Vector3>> tracks(n);
  std::vector<double> times;  // the common clock's, written by vehicle 0's job
  std::vector<FlightEvents> events(n);
  std::vector<size_t> to_fly(n);
  for (size_t i = 0; i < n; ++i) to_fly[i] = i;
  const auto job = [&](size_t j) {
    const size_t i = to_fly[j];
    tracks[i].clear();
    if (i == 0) times.clear();
    Simulation sim(out.profiles[i]);
    long tick = 0;
    out.results[i] = sim.run(
        [&](const TickRecord& r) {
          if (tick++ % every) return;
          tracks[i].push_back(r.truth.state.position);
          if (i == 0) times.push_back(r.t);
        },
        events[i]);
  };
  std::vector<char> done;
  out.flown = run_batch(n, threads, job, stop, &done, progress);
  // fleet.separation_action hold: each new hold flies its vehicles again from
  // the start with it, until no check holds a vehicle not yet held (at most
  // one pass per vehicle: holds only come later each pass).
  if (fp.fleet.separation_action == "hold" && out.flown == n) {
    double at_s = 0.0;
    while (!stop.load() && first_new_hold(fp, tracks, times, events, &at_s, &to_fly)) {
      for (size_t i : to_fly) events[i].hold_at_s = at_s;
      if (run_batch(to_fly.size(), threads, job, stop, &done, {}) != to_fly.size()) out.flown = 0;
    }
  }
  fleet::FleetMetrics metrics(fp.fleet.vehicles, fp.fleet, fp.scenario.window_s[0], fp.scenario.window_s[1]);
  if (out.flown == n) {
    size_t samples = tracks.empty() ? 0 : tracks[0].size();
    for (const auto& t : tracks) samples = std::min(samples, t.size());
    std::vector<Vector3> at(n);
    for (size_t k = 0; k < samples; ++k) {
      for (size_t i = 0; i < n; ++i) at[i] = tracks[i][k];
      metrics.add(times[k], at);
    }
  }
  out.fleet = metrics.summary();
  for (size_t i = 0; i < n; ++i)
    if (events[i].hold_at_s >= 0.0) out.fleet.held.push_back(fp.fleet.vehicles[i].name);
  std::vector<std::string> verdicts;
  for (const SimResult& r : out.results) verdicts.push_back(r.metrics.verdict);
  out.verdict = fleet::verdict(out.fleet, fp.fleet.vehicles, verdicts);
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace quad::sim
