// quad-observer: the disturbance observer, eq. (6), on the measured state and
// the wrench the mixer achieved (actuator_cmd). Runs on each measurement
// (runtime.trigger=input) or on its timer. Holds reset until the plant's clock
// moves (before take-off the ground reaction would look like a disturbance).
#include <spdlog/spdlog.h>

#include <atomic>

#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "disturbance_observer.hpp"
#include "observer_feed.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-observer",
      "Reads quad/sensors/measured_state and quad/attitude/actuator_cmd, publishes\n"
      "quad/observer/disturbance_estimate (Delta-hat for x, y, z, phi, theta, psi).");
  return run_guarded([&]() -> int {
    Node node("observer", opts);
    const Profile& p = node.profile();
    auto meas_reader = node.runtime().make_reader<MeasuredState>(topics::kMeasuredState);
    auto cmd_reader = node.runtime().make_reader<ActuatorCmd>(topics::kActuatorCmd);
    auto est_writer = node.runtime().make_writer<DisturbanceEstimate>(topics::kDisturbanceEstimate);
    node.add_input(meas_reader.get());
    std::atomic<uint64_t> rejected_cmds{0};
    node.add_input(cmd_reader.get(), [&rejected_cmds] { return rejected_cmds.load(); });
    node.add_output(est_writer.get());
    observer::DisturbanceObserver dob;
    dob.configure(p.vehicle, observer::observer_params(p));
    observer::ObserverFeed feed;  // the input rule quadsim shares (observer_feed.hpp)
    feed.configure(p.vehicle, p.failsafe.cmd_timeout_ms);
    StepInterval interval(1.0 / p.rates.observer_hz, 20.0);
    PeriodicLoop loop(p.rates.observer_hz);
    release_phased(loop, p, p.runtime.observer_release_us);
    node.set_loop(&loop);
    ActuatorCmd cmd;
    DisturbanceEstimate out;
    bool running = false;
    uint64_t rejected_reported = 0;
    auto process = [&](const MeasuredState& meas) {
      const double sim = meas.hdr().sim_time();
      bool fresh = false;
      if (cmd_reader->latest(cmd, &fresh) && fresh) {
        if (feed.offer(sim, msgs::rotor_speeds_of(cmd), msgs::achieved_wrench_of(cmd)))
          rejected_reported = feed.rejected();
        else if (feed.rejected() == rejected_reported + 1)  // one event per run of rejections
          node.events().push(sim, "rejected actuator_cmd (non-finite or out-of-range rotor speeds)");
        rejected_cmds.store(feed.rejected());
      }
      if (feed.tick(dob, interval, msgs::rigid_state_of(meas), sim) && !running) {
        spdlog::info("plant clock running: observer active");
        running = true;
      }
      msgs::to_msg(dob.estimate(), &out);
      out.source_stamp_ns(meas.source_stamp_ns());
      est_writer->publish(out, sim);
      node.set_sim_time(sim);
    };
    spdlog::info("waiting for {} and {}", topics::kMeasuredState.name, topics::kActuatorCmd.name);
    node.start();
    run_chain(loop, p.runtime.trigger, *meas_reader, process);  // input: every measurement is one exact DO interval
    node.finish();
    node.runtime().destroy(meas_reader);
    node.runtime().destroy(cmd_reader);
    node.runtime().destroy(est_writer);
    return 0;
  });
}
