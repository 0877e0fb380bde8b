// Parameter sweeps for quadsim (--sweep, --sample): the points to fly, each a
// value for every swept profile key, and the CSV rows of their runs. A grid
// is the cross product of every key's values (the last key varies fastest);
// a sample is a Latin hypercube over the keys' ranges, seeded, so the same
// arguments give the same points.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "../../components/common/metrics.hpp"
#include "../../components/common/params.hpp"

namespace quad::sim {

struct SweepAxis {
  std::string key;
  std::vector<double> values;  // key=v1,v2,... or the n grid values of key=a:b:n
  double lo = 0.0, hi = 0.0;   // key=a:b[:n]: its range (a sample draws in it)
  bool range = false;
};

// "key=a:b:n" (n >= 1 evenly spaced values from a to b), "key=a:b" (a range,
// for --sample), or "key=v1,v2,..."; every value is checked on `base` as the
// profile would (set_number). Throws ConfigError naming the key and why.
SweepAxis parse_sweep_axis(const std::string& spec, const Profile& base);

// The grid's points, or with samples > 0 a Latin hypercube of that many
// points over the axes' ranges (every axis must be a range). Throws ConfigError.
std::vector<std::vector<double>> sweep_points(const std::vector<SweepAxis>& axes, long samples, uint64_t seed);

// The profile of one point (its values set exactly, checked).
Profile at_point(const Profile& base, const std::vector<SweepAxis>& axes, const std::vector<double>& point);

// sweep.csv: the header, and one row per point and seed.
std::string sweep_csv_header(const std::vector<SweepAxis>& axes);
std::string sweep_csv_row(size_t point, const std::vector<double>& values, unsigned long seed, const MetricsSummary& m);

}  // namespace quad::sim
