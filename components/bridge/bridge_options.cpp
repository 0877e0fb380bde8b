// quad-bridge's command line (bridge_options.hpp).
#include "bridge_options.hpp"

#include <fmt/format.h>

#include <boost/asio/ip/address.hpp>

#include "common/cli.hpp"

namespace quad::bridge {

namespace {

const char* kUsage =
    "usage: quad-bridge [--listen ADDR] [--port N] [--token T] [--rate-cap HZ] [--max-clients N]\n"
    "                   [--profile FILE] [--set key=value]... [--domain N] [--qos FILE] [--duration S]\n"
    "                   [--secure [--security-dir DIR] [--identity NAME]]\n"
    "Serves a running flight live on one port: the Foxglove WebSocket protocol (ws://ADDR:PORT,\n"
    "subprotocol foxglove.websocket.v1 or foxglove.sdk.v1: every topic as CDR with its omgidl schema,\n"
    "the controllers' gains as parameters, client publishing on quad/control/select) and the\n"
    "built-in page at http://ADDR:PORT/ (plots, health, a law swap and gain control).\n"
    "  --listen ADDR     address to listen on (default 127.0.0.1); any other needs --token\n"
    "  --port N          TCP port (default 8765; 0: any free one, printed)\n"
    "  --token T         every request and upgrade must carry ?token=T or 'Authorization: Bearer T' (else 401)\n"
    "  --rate-cap HZ     per channel and client: at most HZ samples a second, newest wins (default 50)\n"
    "  --max-clients N   WebSocket clients at once (default 8; more get 503)\n"
    "  --profile FILE    the stack's profile (its gains, estimator, QoS); --set overrides a key\n"
    "  --domain N        DDS domain id (default: the profile's, or $QUAD_DOMAIN_ID)\n"
    "  --vehicle NAME    a fleet's vehicle: its topics under quad/NAME/ (vehicle.name; docs/fleet.md)\n"
    "  --duration S      stop by itself after S seconds\n"
    "  --secure          DDS-Security as identity 'bridge' (a fleet's vehicle's: NAME.bridge; reads every topic,\n"
    "                    writes only quad/control/select)\n"
    "exit codes: 0 ok, 1 runtime failure, 2 bad arguments (a non-loopback --listen without --token)\n";

}  // namespace

Options parse_options(int argc, char** argv) {
  cli::standard_flags(argc, argv, "quad-bridge", kUsage);
  auto usage_error = [](const std::string& m) { cli::usage_error("quad-bridge", m, kUsage); };
  Options o;
  o.security.identity = "bridge";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { if (i + 1 >= argc) usage_error(a + " needs a value"); return argv[++i]; };
    auto number = [&](double lo, double hi) {
      const std::string v = next();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !(x >= lo && x <= hi)) usage_error(a + " expects a number in [" + fmt::format("{}, {}", lo, hi) + "], got '" + v + "'");
      return x;
    };
    if (a == "--listen") o.server.listen = next();
    else if (a == "--port") o.server.port = static_cast<int>(number(0, 65535));
    else if (a == "--token") { o.server.token = next(); if (o.server.token.empty()) usage_error("--token must not be empty"); }
    else if (a == "--rate-cap") o.server.rate_cap_hz = number(0.1, 1000);
    else if (a == "--max-clients") o.server.max_clients = static_cast<int>(number(1, 64));
    else if (a == "--profile") o.profile_file = next();
    else if (a == "--set") o.overrides.push_back(next());
    else if (a == "--vehicle") o.overrides.push_back("vehicle.name=" + next());
    else if (a == "--domain") o.domain = static_cast<int>(number(0, 232));
    else if (a == "--qos") o.qos = next();
    else if (a == "--duration") o.duration_s = number(0, 1e7);
    else if (a == "--secure") o.security.enabled = true;
    else if (a == "--security-dir") { o.security.enabled = true; o.security.dir = next(); }
    else if (a == "--identity") { o.security.enabled = true; o.security.identity = next(); o.identity_given = true; }
    else usage_error("unknown option '" + a + "'");
  }
  if (o.server.listen == "localhost") o.server.listen = "127.0.0.1";
  boost::system::error_code bad_address;
  boost::asio::ip::make_address(o.server.listen, bad_address);
  if (bad_address) usage_error("--listen expects an IP address, got '" + o.server.listen + "'");
  const std::string refusal = listen_refusal(o.server.listen, o.server.token);
  if (!refusal.empty()) usage_error(refusal);
  return o;
}

}  // namespace quad::bridge
