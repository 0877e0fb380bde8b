// quad-bridge: a flight, live, for the Foxglove app and a built-in page
// (docs/live-view.md): every topic as raw CDR (bridge_feed.hpp), served over
// the Foxglove WebSocket protocol and HTTP on one port (bridge_server.hpp).
// It never holds the vehicle back: every thread at SCHED_OTHER, a rate cap per
// channel and client (newest wins), nothing it waits for upstream.
#include <signal.h>

#include <boost/asio.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <future>
#include <thread>

#include "bridge_feed.hpp"
#include "bridge_options.hpp"
#include "bridge_server.hpp"
#include "common/cli.hpp"
#include "common/config.hpp"
#include "dds/node.hpp"

namespace net = boost::asio;
using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const bridge::Options o = bridge::parse_options(argc, argv);
  Profile profile;
  try {
    profile = load_profile(o.profile_file, o.overrides);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "quad-bridge: %s\n", e.what());
    return 2;
  }
  cli::stop_on_signals();
  signal(SIGPIPE, SIG_IGN);
  try {
    bridge::seed_request_ids(static_cast<uint32_t>(monotonic_ns() >> 10));
    RuntimeConfig rc = runtime_config(profile, "bridge_raw");
    if (!o.qos.empty()) rc.qos_file = o.qos;
    rc.domain_id = o.domain >= 0 ? o.domain : domain_id_from_env(profile.runtime.domain_id);
    rc.security = o.security;
    if (!o.identity_given) rc.security.identity = vehicle_identity(profile.vehicle.name, o.security.identity);
    Runtime raw_rt(rc);  // the raw readers' own participant
    rc.participant_name = "bridge";
    Runtime typed_rt(rc);
    bridge::Store store;
    bridge::Feed feed(raw_rt, typed_rt, profile, store, o.server.rate_cap_hz);
    net::io_context io(1);
    std::unique_ptr<bridge::Server> server;
    try {
      server = std::make_unique<bridge::Server>(io, o.server, feed.channels(), store, profile,
                                                [&feed](const bridge::SelectRequest& r) { feed.publish(r); });
    } catch (const boost::system::system_error& e) {
      std::fprintf(stderr, "quad-bridge: cannot listen on %s:%d: %s\n", o.server.listen.c_str(), o.server.port, e.what());
      return 1;
    }
    server->start();
    const std::string url = "http://" + o.server.listen + ":" + std::to_string(server->port()) + "/" +
                            (o.server.token.empty() ? "" : "?token=" + o.server.token);
    spdlog::info("serving {} topics on ws://{}:{} (Foxglove) and the page at {} (rate cap {} Hz per channel)", feed.topic_count(),
                 o.server.listen, server->port(), url, o.server.rate_cap_hz);
    std::printf("quad-bridge: page at %s\n", url.c_str());
    std::fflush(stdout);
    std::thread io_thread([&] { io.run(); });
    const int64_t started = monotonic_ns();
    const double cpu_total0 = bridge::process_cpu_s();
    net::post(io, [&] {
      server->start_ticks([&](int64_t) {  // the DDS side on the io thread's tick
        feed.update_readers();
        feed.drain();
      });
    });
    while (!cli::stop_requested() && !(o.duration_s > 0 && monotonic_ns() - started > static_cast<int64_t>(o.duration_s * 1e9)))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const double wall_s = (monotonic_ns() - started) * 1e-9;
    const double cpu_avg = 100.0 * (bridge::process_cpu_s() - cpu_total0) / std::max(wall_s, 1e-9);
    std::promise<std::string> summary;
    net::post(io, [&] { summary.set_value(server->summary(wall_s)); });
    const std::string line = summary.get_future().get();
    io.stop();
    io_thread.join();
    spdlog::info("summary: {:.1f} s, CPU {:.1f} % of one core; {}{}", wall_s, cpu_avg, line,
                 store.undecodable ? fmt::format(", {} undecodable samples", store.undecodable) : std::string());
    return 0;
  } catch (const RuntimeError& e) {
    std::fprintf(stderr, "quad-bridge: %s\n", e.what());
    return 2;
  }
}
