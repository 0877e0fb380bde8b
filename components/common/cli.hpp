// The command-line conventions every tool and node shares (docs/command-line.md): --help / -h prints the usage to stdout and exits 0, --version prints
// the version and exits 0, a bad argument prints the reason and the usage to
// stderr and exits 2. Tools call standard_flags() before their own parsing.
#pragma once
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>

#ifndef QUAD_VERSION
#define QUAD_VERSION "unknown"
#endif

namespace quad::cli {

inline const char* version() { return QUAD_VERSION; }

// Scans argv up to "--" (after it the arguments are another program's, e.g.
// quad-supervise's child): --help/-h anywhere, also after a subcommand
// ("quadctl swap --help"), and --version win over everything else.
inline void standard_flags(int argc, char** argv, const char* tool, const std::string& usage) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--") return;
    if (a == "--help" || a == "-h") {
      std::fputs(usage.c_str(), stdout);
      std::exit(0);
    }
    if (a == "--version") {
      std::printf("%s %s\n", tool, version());
      std::exit(0);
    }
  }
}

[[noreturn]] inline void usage_error(const char* tool, const std::string& message, const std::string& usage) {
  std::fprintf(stderr, "%s: %s\n%s", tool, message.c_str(), usage.c_str());
  std::exit(2);
}

// A whole number in [lo, hi], all of `text`; false if it is not one.
inline bool parse_count(const std::string& text, long lo, long hi, long* out) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

// SIGINT and SIGTERM set stop_requested() (no SA_RESTART: a sleep or a wait
// returns EINTR, so the tool sees the request at once).
inline std::atomic<bool>& stop_flag() {
  static std::atomic<bool> flag{false};
  return flag;
}
inline bool stop_requested() { return stop_flag().load(std::memory_order_relaxed); }
inline void stop_on_signals() {
  stop_flag();  // constructed before a handler can run
  struct sigaction sa {};
  sa.sa_handler = [](int) { stop_flag().store(true, std::memory_order_relaxed); };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace quad::cli
