// Where a slower consumer's loop (position, trajectory) releases under
// runtime.trigger=phased (docs/realtime.md#chain-pacing). Its input is one plant
// tick in every N (the decimated sample); a fixed offset in the profile
// would have to know where that tick falls on this host's clock, and that is
// the plant host's. This learns it from the arrivals instead: the release goes
// just after where, inside the loop's period of the local clock, the samples
// of the last window arrived (a high quantile of their phases, plus a margin),
// so nearly every release finds its sample waiting and the loop ticks on its
// own timer; a later one is taken on arrival (PeriodicLoop::run_released).
// A window at a time, it follows a drift of the two clocks or a changed link.
// Pure: arrival times in, an offset out; no clock, no allocation after
// construction.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <vector>

namespace quad {

class ReleaseAligner {
 public:
  // window: arrivals per estimate; quantile: of their phases, the one the
  // release follows (0.95: one sample in twenty may come after the release);
  // margin_ns: after that phase.
  ReleaseAligner(int64_t period_ns, int window = 100, double quantile = 0.95, int64_t margin_ns = 100'000)
      : period_ns_(period_ns), quantile_(quantile), margin_ns_(margin_ns), window_(static_cast<size_t>(std::max(window, 1))) {
    phases_.reserve(window_);
  }

  // One input sample's arrival [ns, the loop's clock]. The first one sets an
  // offset at once (that arrival plus twice the margin); true when the offset
  // changed (the loop then retimes its next release).
  bool add(int64_t arrival_ns) {
    if (!aligned_) {
      aligned_ = true;
      reference_ns_ = arrival_ns;
      offset_ns_ = wrap_up(arrival_ns + 2 * margin_ns_);
      return true;
    }
    // Phase relative to the reference's, in [-period/2, period/2): a window
    // that straddles the period's boundary stays one cluster.
    phases_.push_back(centred(arrival_ns - reference_ns_));
    if (phases_.size() < window_) return false;
    const size_t k = std::min(phases_.size() - 1, static_cast<size_t>(quantile_ * static_cast<double>(phases_.size())));
    std::nth_element(phases_.begin(), phases_.begin() + static_cast<std::ptrdiff_t>(k), phases_.end());
    reference_ns_ += phases_[k];  // re-centred on this window's cluster: follows a drift
    phases_.clear();
    const int64_t next_offset = wrap_up(reference_ns_ + margin_ns_);
    // The first window replaces the one-sample guess; later ones move the
    // release only by more than half the margin (no churn).
    const bool first_window = !estimated_;
    estimated_ = true;
    if (!first_window && std::llabs(centred(next_offset - offset_ns_)) < margin_ns_ / 2) return false;
    if (!first_window) ++retimes_;
    const bool moved = next_offset != offset_ns_;
    offset_ns_ = next_offset;
    return moved;
  }

  bool aligned() const { return aligned_; }
  int64_t offset_ns() const { return offset_ns_; }  // in [0, period)
  uint64_t retimes() const { return retimes_; }      // offset changes after the first window's

 private:
  int64_t wrap_up(int64_t t) const { return ((t % period_ns_) + period_ns_) % period_ns_; }
  int64_t centred(int64_t d) const {
    const int64_t w = wrap_up(d);
    return w >= period_ns_ / 2 ? w - period_ns_ : w;
  }

  int64_t period_ns_;
  double quantile_;
  int64_t margin_ns_;
  size_t window_;
  std::vector<int64_t> phases_;
  bool aligned_ = false;    // the first arrival placed a release
  bool estimated_ = false;  // a whole window did
  int64_t reference_ns_ = 0;
  int64_t offset_ns_ = 0;
  uint64_t retimes_ = 0;
};

}  // namespace quad
