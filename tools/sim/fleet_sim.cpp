#include "fleet_sim.hpp"

#include <chrono>
#include <cmath>

namespace quad::sim {

FleetResult run_fleet(const Profile& fp, int threads, const std::atomic<bool>& stop,
                      const std::function<void(const BatchProgress&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const size_t n = fp.fleet.vehicles.size();
  FleetResult out;
  for (size_t i = 0; i < n; ++i) out.profiles.push_back(fleet::vehicle_profile(fp, i));
  out.results.resize(n);
  // Positions at 100 Hz of sim time (every vehicle's plant ticks on the same clock from t = 0).
  const long every = std::max(1L, std::lround(fp.rates.plant_hz / 100.0));
  std::vector<std::vector<Vector3>> tracks(n);
  std::vector<double> times;  // the common clock's, written by vehicle 0's job
  const auto job = [&](size_t i) {
    Simulation sim(out.profiles[i]);
    long tick = 0;
    out.results[i] = sim.run([&](const TickRecord& r) {
      if (tick++ % every) return;
      tracks[i].push_back(r.truth.state.position);
      if (i == 0) times.push_back(r.t);
    });
  };
  std::vector<char> done;
  out.flown = run_batch(n, threads, job, stop, &done, progress);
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
  std::vector<std::string> verdicts;
  for (const SimResult& r : out.results) verdicts.push_back(r.metrics.verdict);
  out.verdict = fleet::verdict(out.fleet, fp.fleet.vehicles, verdicts);
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace quad::sim
