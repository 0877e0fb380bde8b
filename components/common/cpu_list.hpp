// CPU affinity specifications ("runtime.cpus"): "" or "none" (no pinning), "last" (the
// highest CPU the process may use), or a list like "1", "0,2" or "0-3". Pure
// parsing here; components/dds (apply_cpu_affinity) pins every thread of a
// node with it once the node's inputs are live.
#pragma once
#include <string>
#include <vector>

namespace quad {

struct CpuSpec {
  bool none = true;          // "": leave the scheduler's choice
  bool last = false;         // "last"
  std::vector<int> cpus;     // explicit list, ascending, no duplicates
};

// False with a reason for anything else than the forms above.
inline bool parse_cpu_spec(const std::string& text, CpuSpec* out, std::string* error) {
  *out = CpuSpec{};
  if (text.empty() || text == "none") return true;
  out->none = false;
  if (text == "last") { out->last = true; return true; }
  auto bad = [&](const std::string& why) {
    *error = "'" + text + "': " + why + " (expected none, last or a CPU list like 1 or 0,2-3)";
    return false;
  };
  size_t i = 0;
  auto number = [&](int* v) {
    if (i >= text.size() || text[i] < '0' || text[i] > '9') return false;
    long n = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      n = n * 10 + (text[i++] - '0');
      if (n > 4095) return false;
    }
    *v = static_cast<int>(n);
    return true;
  };
  std::vector<bool> seen(4096, false);
  while (i < text.size()) {
    int lo = 0, hi = 0;
    if (!number(&lo)) return bad("not a CPU number (0-4095)");
    hi = lo;
    if (i < text.size() && text[i] == '-') {
      ++i;
      if (!number(&hi)) return bad("not a CPU number (0-4095)");
      if (hi < lo) return bad("descending range");
    }
    for (int c = lo; c <= hi; ++c) seen[c] = true;
    if (i < text.size()) {
      if (text[i] != ',') return bad("unexpected character");
      if (++i == text.size()) return bad("trailing comma");
    }
  }
  for (int c = 0; c < 4096; ++c) if (seen[c]) out->cpus.push_back(c);
  return true;
}

}  // namespace quad
