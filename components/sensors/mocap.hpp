// Motion-capture emulation (docs/estimation.md): position and yaw of the
// vehicle sampled at estimator.mocap_hz with white noise, delivered
// estimator.mocap_latency_ms after the moment they measure, lost at random
// and in the profile's dropout windows. Pure core: the caller passes time and
// the true state each tick; a fixed ring, no allocation after configure().
#pragma once
#include <array>
#include <cmath>
#include <vector>

#include "../common/dynamics.hpp"
#include "../common/params.hpp"
#include "../common/random.hpp"
#include "../common/time_windows.hpp"

namespace quad::sensors {

struct MocapSample {
  double t_s = 0.0;                      // the moment it measures (sim time) [s]
  Vector3 position = Vector3::Zero();    // world [m]
  double yaw_rad = 0.0;                  // psi, wrapped to [-pi, pi)
};

class MocapSensor {
 public:
  void configure(const EstimatorParams& p, unsigned long seed) {
    p_ = p;
    dropouts_ = parse_time_windows(p.mocap_dropouts);
    rng_.seed_with(seed * 0x9E3779B97F4A7C15ull + 11);  // its own stream: the IMU's noise does not change
    period_s_ = 1.0 / p.mocap_hz;
    next_sample_s_ = 0.0;
    head_ = tail_ = 0;
  }
  // The plant tick at t_s with the true state then: takes a sample when one is due.
  void step(double t_s, const RigidState& truth) {
    if (t_s + 1e-9 < next_sample_s_) return;
    while (next_sample_s_ <= t_s + 1e-9) next_sample_s_ += period_s_;
    if (in_any_window(dropouts_, t_s)) { ++dropped_; return; }
    if (p_.mocap_loss_pct > 0.0 && 100.0 * rng_.uniform01() < p_.mocap_loss_pct) { ++lost_; return; }
    MocapSample s;
    s.t_s = t_s;
    for (int i = 0; i < 3; ++i) s.position[i] = truth.position[i] + p_.mocap_position_std_m * rng_.normal();
    s.yaw_rad = wrap_pi(truth.attitude[2] + p_.mocap_yaw_std_rad * rng_.normal());
    if (tail_ - head_ == ring_.size()) ++head_;  // cannot happen within the validated latency; keep the newest
    ring_[tail_++ % ring_.size()] = s;
  }
  // The oldest sample delivered by t_s (measured at least the latency before); false if none.
  bool deliver(double t_s, MocapSample* out) {
    if (head_ == tail_) return false;
    const MocapSample& s = ring_[head_ % ring_.size()];
    if (s.t_s + 1e-3 * p_.mocap_latency_ms > t_s + 1e-9) return false;
    *out = s;
    ++head_;
    return true;
  }
  unsigned long dropped() const { return dropped_; }  // in dropout windows
  unsigned long lost() const { return lost_; }        // at random

 private:
  EstimatorParams p_;
  std::vector<TimeWindow> dropouts_;
  Random rng_;
  double period_s_ = 0.01, next_sample_s_ = 0.0;
  std::array<MocapSample, 128> ring_{};  // 100 ms at 1 kHz: beyond the latency's range
  size_t head_ = 0, tail_ = 0;
  unsigned long dropped_ = 0, lost_ = 0;
};

}  // namespace quad::sensors
