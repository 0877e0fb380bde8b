// Exclusive ownership decided by the reader (docs/fault-tolerance.md#hot-standby;
// a departure from the shared design's DDS EXCLUSIVE ownership, docs/departures.md). Fast DDS drops an owner at
// the reader's deadline, so every stall of this shared VM longer than it
// handed a standby pair over and back. Here the owner keeps the topic until
// it has been silent for longer than the hand-over time *beyond what the
// machine itself stalled* (the probe's log) and beyond what the challenger
// was silent too, or until a stronger writer speaks. Pure: the caller passes
// arrival times and the machine's stalled time; no clock, no DDS.
#pragma once
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>

namespace quad {

// Hand-over times of the exclusive topics (the one place; dds/topics.hpp and
// the recorder's replay use them). actuator_cmd: above its 3 ms deadline, as
// a VM stall delays the active controller's delivery by up to ~4 ms without
// any fault (no hand-over then); still under the 10 ms failover target.
inline constexpr int64_t kActuatorCmdHandoverNs = 5'000'000;
inline constexpr int64_t kAttitudeSetpointHandoverNs = 10'000'000;  // its deadline

// A writer's id for the arbiter: FNV-1a over its identity bytes (the DDS
// writer GUID live, the instance name in a recording).
inline uint64_t writer_key(const uint8_t* bytes, size_t size) {
  uint64_t h = 1469598103934665603ULL;
  for (size_t i = 0; i < size; ++i) h = (h ^ bytes[i]) * 1099511628211ULL;
  return h;
}

class OwnerArbiter {
 public:
  explicit OwnerArbiter(int64_t handover_ns = 3'000'000) : handover_ns_(handover_ns) {}
  void set_handover_ns(int64_t ns) { handover_ns_ = ns; }

  // A sample from `writer` (any stable id of the writing endpoint) declaring
  // `strength` arrived at `now_ns`. `machine_stalled_ns(from, to)` is how long
  // the machine was stalled within [from, to]. True: the sample is the
  // owner's (apply it); false: ignore it.
  template <typename StalledFn>
  bool offer(uint64_t writer, uint32_t strength, int64_t now_ns, StalledFn&& machine_stalled_ns) {
    if (has_owner_ && writer == owner_) {  // the owner: refresh (its strength may have changed: promote)
      owner_strength_ = strength;
      owner_last_ns_ = now_ns;
      return true;
    }

    const int64_t challenger_prev_ns = remember(writer, now_ns);
    bool take = !has_owner_ || strength > owner_strength_;
    if (!take) {
      // A weaker or equal writer takes over only from an owner that is really
      // silent: not while the machine stalled, and not for the part of the
      // silence the challenger itself shared (both stalled: no fault of the owner).
      const int64_t silence = now_ns - owner_last_ns_;
      if (silence > handover_ns_) {
        const int64_t shared = challenger_prev_ns > 0 ? now_ns - std::max(challenger_prev_ns, owner_last_ns_) : 0;
        const int64_t excused = std::max<int64_t>(machine_stalled_ns(owner_last_ns_, now_ns), shared);
        take = silence - excused > handover_ns_;
      }
    }
    if (!take) return false;
    if (has_owner_) ++changes_;
    has_owner_ = true;
    owner_ = writer;
    owner_strength_ = strength;
    owner_last_ns_ = now_ns;
    return true;
  }

  bool has_owner() const { return has_owner_; }
  uint64_t owner() const { return owner_; }
  uint32_t owner_strength() const { return owner_strength_; }
  uint64_t changes() const { return changes_; }

 private:
  int64_t handover_ns_;
  bool has_owner_ = false;
  uint64_t owner_ = 0;
  uint32_t owner_strength_ = 0;
  int64_t owner_last_ns_ = 0;
  uint64_t changes_ = 0;
  // The last arrival of each non-owner writer (fixed: a standby pair, an
  // injector; more writers than slots just lose the shared-silence excuse).
  struct Seen { uint64_t writer = 0; int64_t last_ns = 0; };
  std::array<Seen, 8> seen_{};
  size_t next_slot_ = 0;
  int64_t remember(uint64_t writer, int64_t now_ns) {  // returns the previous arrival (0: none)
    for (auto& s : seen_)
      if (s.last_ns > 0 && s.writer == writer) { const int64_t prev = s.last_ns; s.last_ns = now_ns; return prev; }
    seen_[next_slot_] = {writer, now_ns};
    next_slot_ = (next_slot_ + 1) % seen_.size();
    return 0;
  }
};

// A --standby instance's hold-off on the exclusive topics
// (runtime.standby_grace_ms): the readers' arbiter gives a topic with no owner
// to the first writer it hears, so a standby that spoke first at launch owned
// it until the active instance took it: an owner change with no fault. Counts
// from the first call, which a controller makes once its inputs are complete;
// a promotion above the start-up strength ends it. Loop thread only; `now_ns`
// (the caller's clock) is read only while the grace lasts.
class StandbyGrace {
 public:
  StandbyGrace(bool standby, int grace_ms, uint32_t strength)
      : grace_ns_(standby ? static_cast<int64_t>(grace_ms) * 1'000'000 : 0), start_strength_(strength), done_(!standby) {}
  // True: step the law but publish nothing on the exclusive topic.
  template <typename NowFn> bool holding(NowFn&& now_ns, uint32_t strength) {
    if (done_) return false;
    const int64_t now = now_ns();
    if (since_ns_ < 0) since_ns_ = now;
    done_ = now - since_ns_ >= grace_ns_ || strength > start_strength_;
    return !done_;
  }

 private:
  int64_t grace_ns_;
  uint32_t start_strength_;
  int64_t since_ns_ = -1;
  bool done_;
};

}  // namespace quad
