// When a loop gives way to its own inputs (docs/realtime.md#starved-inputs).
//
// A node's loop runs above its Fast DDS threads (runtime.rt_priority 80 over
// runtime.dds_priority 70), so that the library's bursts never delay a tick.
// When the CPU has less to give than the loops alone need (the host's
// episodes: a vCPU slowed 5-10x for ~30 ms, traced; or a CPU taken from
// above, tools/squeeze.py), the loops keep the whole CPU and the receive
// threads below them never run: every input of the chain stops for the whole
// overload, although each loop wakes on time. The guard tells a loop to drop
// to its receive threads' priority once its input has been missing at
// `after_releases` releases in a row, and to come back once input has come at
// `recover_releases` releases in a row. At one priority SCHED_FIFO runs the
// loop and the receive threads in turn, so the inputs flow at the rate the
// CPU allows; while inputs come, nothing changes.
//
// Pure logic: no clock, no system call (the loop applies the change).
#pragma once
#include <cstdint>

namespace quad {

class StarvationGuard {
 public:
  enum class Change { kNone, kLower, kRaise };

  // after_releases <= 0: never lowers.
  StarvationGuard(int after_releases, int recover_releases)
      : after_(after_releases), recover_(recover_releases < 1 ? 1 : recover_releases) {}

  // One release of the loop: whether any input came for it.
  Change step(bool input_came) {
    if (after_ <= 0) return Change::kNone;
    if (input_came) {
      missed_ = 0;
      if (lowered_ && ++came_ >= recover_) {
        lowered_ = false;
        came_ = 0;
        return Change::kRaise;
      }
      return Change::kNone;
    }
    came_ = 0;
    if (!lowered_ && ++missed_ >= after_) {
      lowered_ = true;
      missed_ = 0;
      ++lowerings_;
      return Change::kLower;
    }
    return Change::kNone;
  }

  bool lowered() const { return lowered_; }
  uint64_t lowerings() const { return lowerings_; }

 private:
  int after_, recover_;
  int missed_ = 0, came_ = 0;
  bool lowered_ = false;
  uint64_t lowerings_ = 0;
};

}  // namespace quad
