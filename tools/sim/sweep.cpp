#include "sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>

#include "../../components/common/config.hpp"
#include "../../components/common/random.hpp"

namespace quad::sim {

namespace {

[[noreturn]] void bad(const std::string& key, const std::string& why) {
  throw ConfigError("--sweep '" + key + "': " + why);
}

double number(const std::string& key, const std::string& text) {
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    bad(key, "'" + text + "' is not a number");
  }
  if (used != text.size() || !std::isfinite(v)) bad(key, "'" + text + "' is not a finite number");
  return v;
}

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, sep)) parts.push_back(part);
  if (!text.empty() && text.back() == sep) parts.emplace_back();
  return parts;
}

// %.17g: a value in the CSV reads back as the double that flew.
std::string exact(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

SweepAxis parse_sweep_axis(const std::string& spec, const Profile& base) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0) bad(spec, "expected key=a:b:n, key=a:b or key=v1,v2,...");
  SweepAxis axis;
  axis.key = spec.substr(0, eq);
  const std::string value = spec.substr(eq + 1);
  if (value.empty()) bad(axis.key, "no values");
  if (value.find(':') != std::string::npos) {
    const auto parts = split(value, ':');
    if (parts.size() < 2 || parts.size() > 3) bad(axis.key, "expected a:b:n or a:b, got '" + value + "'");
    axis.range = true;
    axis.lo = number(axis.key, parts[0]);
    axis.hi = number(axis.key, parts[1]);
    if (axis.hi < axis.lo) bad(axis.key, "empty range " + value + " (b < a)");
    if (parts.size() == 3) {
      const double n = number(axis.key, parts[2]);
      if (n < 1 || n != std::floor(n) || n > 100000) bad(axis.key, "n must be a whole number >= 1, got '" + parts[2] + "'");
      const long count = static_cast<long>(n);
      for (long i = 0; i < count; ++i)
        axis.values.push_back(count == 1 ? axis.lo : axis.lo + (axis.hi - axis.lo) * static_cast<double>(i) / (count - 1));
    }
  } else {
    for (const std::string& v : split(value, ',')) axis.values.push_back(number(axis.key, v));
  }
  Profile probe = base;  // the key is numeric and every value (and the range's ends) in its range
  std::vector<double> check = axis.values;
  if (axis.range) check.insert(check.end(), {axis.lo, axis.hi});
  for (double v : check) set_number(probe, axis.key, v);
  return axis;
}

std::vector<std::vector<double>> sweep_points(const std::vector<SweepAxis>& axes, long samples, uint64_t seed) {
  std::vector<std::vector<double>> points;
  if (axes.empty()) return points;
  if (samples > 0) {
    for (const SweepAxis& a : axes)
      if (!a.range) bad(a.key, "--sample needs a range key=a:b");
    // Latin hypercube: each axis's range in `samples` strata, one point in
    // each, the strata of the axes paired by independent permutations.
    Random rng(seed * 0x9E3779B97F4A7C15ull + 29);
    points.assign(static_cast<size_t>(samples), std::vector<double>(axes.size()));
    for (size_t k = 0; k < axes.size(); ++k) {
      std::vector<long> strata(static_cast<size_t>(samples));
      std::iota(strata.begin(), strata.end(), 0L);
      for (size_t i = strata.size(); i > 1; --i) std::swap(strata[i - 1], strata[rng.next_u64() % i]);
      for (size_t i = 0; i < points.size(); ++i)
        points[i][k] = axes[k].lo + (axes[k].hi - axes[k].lo) * (strata[i] + rng.uniform01()) / samples;
    }
    return points;
  }
  for (const SweepAxis& a : axes)
    if (a.values.empty()) bad(a.key, "a grid needs values: key=a:b:n or key=v1,v2,...");
  std::vector<size_t> index(axes.size(), 0);
  for (;;) {
    std::vector<double> p(axes.size());
    for (size_t k = 0; k < axes.size(); ++k) p[k] = axes[k].values[index[k]];
    points.push_back(p);
    size_t k = axes.size();
    while (k > 0 && ++index[k - 1] == axes[k - 1].values.size()) index[--k] = 0;
    if (k == 0) break;
  }
  return points;
}

Profile at_point(const Profile& base, const std::vector<SweepAxis>& axes, const std::vector<double>& point) {
  Profile p = base;
  for (size_t k = 0; k < axes.size(); ++k) set_number(p, axes[k].key, point[k]);
  validate(p);
  return p;
}

std::string sweep_csv_header(const std::vector<SweepAxis>& axes) {
  std::string h = "point";
  for (const SweepAxis& a : axes) h += "," + a.key;
  h += ",seed,rmse_x_m,rmse_y_m,rmse_z_m,max_x_m,max_y_m,max_z_m,rmse_phi_rad,rmse_theta_rad,rmse_psi_rad,"
       "observer_rmse_x,observer_rmse_y,observer_rmse_z,observer_rmse_phi,observer_rmse_theta,observer_rmse_psi,"
       "tv_u1_per_s,tv_uphi_per_s,tv_utheta_per_s,tv_upsi_per_s,saturation_fraction,verdict\n";
  return h;
}

std::string sweep_csv_row(size_t point, const std::vector<double>& values, unsigned long seed, const MetricsSummary& m) {
  std::string r = std::to_string(point);
  for (double v : values) r += "," + exact(v);
  r += "," + std::to_string(seed);
  for (const auto* group : {&m.rmse_m, &m.max_m, &m.rmse_rad})
    for (double v : *group) r += "," + exact(v);
  for (double v : m.observer_rmse) r += "," + exact(v);
  for (double v : m.tv_per_s) r += "," + exact(v);
  r += "," + exact(m.saturation_fraction) + "," + m.verdict + "\n";
  return r;
}

}  // namespace quad::sim
