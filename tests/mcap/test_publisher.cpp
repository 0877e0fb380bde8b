// Publishes N samples with known values on a few topics (reference,
// actuator_cmd, control/select, health) for the MCAP round-trip test:
// sample k has seq k, sim_time k ms and values verify_mcap.mjs recomputes.
//   mcap_test_publisher --domain D --count N [--matched M] [--rate HZ]
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "dds/periodic_loop.hpp"
#include "dds/runtime.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  int domain = 0, count = 200, matched = 2;
  double rate_hz = 200.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--domain") domain = std::atoi(argv[i + 1]);
    else if (a == "--count") count = std::atoi(argv[i + 1]);
    else if (a == "--matched") matched = std::atoi(argv[i + 1]);
    else if (a == "--rate") rate_hz = std::atof(argv[i + 1]);
  }
  RuntimeConfig rc;
  rc.domain_id = domain;
  Runtime rt(rc);
  auto ref_w = rt.make_writer<Reference>(topics::kReference);
  auto cmd_w = rt.make_writer<ActuatorCmd>(topics::kActuatorCmd, {10});
  auto sel_w = rt.make_writer<ControlSelect>(topics::kControlSelect);
  auto health_w = rt.make_writer<Health>(topics::kHealth);
  for (int i = 0; i < 1000 && (ref_w->matched() < matched || cmd_w->matched() < matched || sel_w->matched() < matched ||
                               health_w->matched() < matched); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  PeriodicLoop loop(rate_hz);
  std::atomic<bool> stop{false};
  int k = 0;
  Reference ref;
  ActuatorCmd cmd;
  cmd.law("stntsmc");
  cmd.instance("test_pub");
  ControlSelect sel;
  sel.target("attitude");
  sel.law("ntsmc");
  sel.parameters().resize(2);
  sel.parameters()[0].key("tau1");
  sel.parameters()[1].key("tau2");
  Health h;
  h.component_name("test_pub");
  h.latency().resize(3);
  h.events().resize(2);
  loop.run(stop, [&](int64_t) {
    ++k;
    const double t = k * 0.001;
    ref.position({1.0 * k, 2.0 * k, 3.0 * k});
    ref.yaw(k / 10.0);
    ref_w->publish(ref, t);
    for (int i = 0; i < 4; ++i) cmd.rotor_speed()[i] = 100.0 * (i + 1) + k;
    cmd_w->publish(cmd, t);
    sel.parameters()[0].value(k * 1.5);
    sel_w->publish(sel, t);
    h.latency()[2].p99_us(k + 0.5);
    h.events()[1] = "event " + std::to_string(k);
    health_w->publish(h, t);
    if (k >= count) stop = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // reliable topics: let them drain
  std::printf("published %d samples on 4 topics\n", count);
  return 0;
}
