#include <catch2/catch.hpp>

#include "common/histogram.hpp"

using namespace quad;

TEST_CASE("histogram percentiles from known inputs") {
  LatencyHistogram h;
  for (int i = 1; i <= 1000; ++i) h.add(i);  // 1..1000 us uniformly
  const auto s = h.stats();
  CHECK(s.count == 1000);
  CHECK(s.mean_us == Approx(500.5));
  CHECK(s.p50_us == Approx(500).margin(1));
  CHECK(s.p90_us == Approx(900).margin(1));
  CHECK(s.p99_us == Approx(990).margin(1));
  CHECK(s.p999_us == Approx(999).margin(1));
  CHECK(s.max_us == 1000);
}

TEST_CASE("histogram: coarse bins, overflow, exact max, merge") {
  LatencyHistogram h;
  for (int i = 0; i < 98; ++i) h.add(10);
  h.add(5000);
  h.add(2e6);  // 2 s: overflow
  auto s = h.stats();
  CHECK(s.p50_us == Approx(11));
  CHECK(s.p99_us == Approx(5050));  // the 50 us bin holding 5000
  CHECK(s.max_us == 2e6);
  CHECK(h.quantile(1.0) == 2e6);
  LatencyHistogram other;
  other.add(-3);  // negative counts as 0
  h.merge(other);
  CHECK(h.count() == 101);
  CHECK(LatencyHistogram().stats().p99_us == 0);
}
