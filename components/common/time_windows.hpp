// Windows of sim time written "T:MS; T:MS" (from T [s], for MS [ms]): the
// motion-capture dropouts of a profile (docs/estimation.md). Parsed once at
// configuration; `contains` is allocation-free.
#pragma once
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace quad {

struct TimeWindow {
  double start_s = 0.0;
  double duration_ms = 0.0;
  bool contains(double t_s) const { return t_s >= start_s && t_s < start_s + 1e-3 * duration_ms; }
};

// Throws std::invalid_argument with the offending item on bad text.
inline std::vector<TimeWindow> parse_time_windows(const std::string& text) {
  std::vector<TimeWindow> out;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ';')) {
    const auto first = item.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    item = item.substr(first, item.find_last_not_of(" \t") - first + 1);
    const auto colon = item.find(':');
    if (colon == std::string::npos) throw std::invalid_argument("expected T:MS, got '" + item + "'");
    TimeWindow w;
    size_t used_t = 0, used_ms = 0;
    try {
      w.start_s = std::stod(item.substr(0, colon), &used_t);
      w.duration_ms = std::stod(item.substr(colon + 1), &used_ms);
    } catch (const std::logic_error&) {
      throw std::invalid_argument("expected numbers in T:MS, got '" + item + "'");
    }
    if (used_t != colon || used_ms != item.size() - colon - 1)
      throw std::invalid_argument("expected numbers in T:MS, got '" + item + "'");
    if (!std::isfinite(w.start_s) || !std::isfinite(w.duration_ms) || w.start_s < 0.0 || w.duration_ms < 0.0)
      throw std::invalid_argument("T and MS must be finite and >= 0 in '" + item + "'");
    out.push_back(w);
  }
  return out;
}

inline bool in_any_window(const std::vector<TimeWindow>& windows, double t_s) {
  for (const TimeWindow& w : windows)
    if (w.contains(t_s)) return true;
  return false;
}

}  // namespace quad
