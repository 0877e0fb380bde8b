// Fixed-memory latency/jitter histogram: no allocation per sample.
// 1 us bins up to 2 ms, 50 us bins up to 100 ms, one overflow bin; count,
// mean and max are exact. Values in microseconds (negative values count as 0:
// callers pass |error| for period errors).
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

namespace quad {

struct HistogramStats {
  uint64_t count = 0;
  double mean_us = 0, p50_us = 0, p90_us = 0, p99_us = 0, p999_us = 0, max_us = 0;
};

class LatencyHistogram {
 public:
  static constexpr int kFineBins = 2000;      // [0, 2000) us at 1 us
  static constexpr int kCoarseBins = 1960;    // [2000, 100000) us at 50 us
  static constexpr double kCoarseWidthUs = 50.0;
  static constexpr int kBins = kFineBins + kCoarseBins + 1;  // + overflow

  void add(double value_us) {
    if (!(value_us >= 0.0)) value_us = 0.0;  // also maps NaN to 0
    int bin;
    if (value_us < kFineBins) bin = static_cast<int>(value_us);
    else if (value_us < kFineBins + kCoarseBins * kCoarseWidthUs)
      bin = kFineBins + static_cast<int>((value_us - kFineBins) / kCoarseWidthUs);
    else bin = kBins - 1;
    ++bins_[bin];
    ++count_;
    sum_ += value_us;
    max_ = std::max(max_, value_us);
  }
  void merge(const LatencyHistogram& other) {
    for (int i = 0; i < kBins; ++i) bins_[i] += other.bins_[i];
    count_ += other.count_;
    sum_ += other.sum_;
    max_ = std::max(max_, other.max_);
  }
  void clear() { *this = LatencyHistogram(); }
  uint64_t count() const { return count_; }

  // Upper edge of the bin holding the q-quantile (bounded by the exact max).
  double quantile(double q) const {
    if (count_ == 0) return 0.0;
    const uint64_t rank = static_cast<uint64_t>(std::ceil(q * static_cast<double>(count_)));
    uint64_t seen = 0;
    for (int i = 0; i < kBins; ++i) {
      seen += bins_[i];
      if (seen >= std::max<uint64_t>(rank, 1)) return std::min(upper_edge(i), max_);
    }
    return max_;
  }
  HistogramStats stats() const {
    HistogramStats s;
    s.count = count_;
    s.mean_us = count_ ? sum_ / static_cast<double>(count_) : 0.0;
    s.p50_us = quantile(0.50);
    s.p90_us = quantile(0.90);
    s.p99_us = quantile(0.99);
    s.p999_us = quantile(0.999);
    s.max_us = max_;
    return s;
  }

 private:
  static double upper_edge(int bin) {
    if (bin < kFineBins) return bin + 1.0;
    if (bin < kFineBins + kCoarseBins) return kFineBins + (bin - kFineBins + 1) * kCoarseWidthUs;
    return 1e300;
  }
  std::array<uint64_t, kBins> bins_{};
  uint64_t count_ = 0;
  double sum_ = 0.0, max_ = 0.0;
};

}  // namespace quad
