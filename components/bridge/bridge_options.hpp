// quad-bridge's command line (docs/command-line.md#quad-bridge).
#pragma once
#include <string>
#include <vector>

#include "bridge_server.hpp"
#include "dds/security.hpp"

namespace quad::bridge {

struct Options {
  ServerOptions server;
  std::string qos, profile_file;
  std::vector<std::string> overrides;
  int domain = -1;
  double duration_s = 0.0;
  dds::SecurityConfig security;
  bool identity_given = false;  // --identity; else 'bridge' (a fleet's vehicle's: NAME.bridge)
};

// The options, or exit 2 with the reason and the usage (a non-loopback
// --listen without --token is refused); --help and --version exit 0.
Options parse_options(int argc, char** argv);

}  // namespace quad::bridge
