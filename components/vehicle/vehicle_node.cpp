// quad-vehicle: every component that flies one vehicle (plant, sensors, the
// estimator with estimator.kind ekf, observer, trajectory, position and
// attitude) as threads of one process on one participant, as ROS 2's
// component containers and PX4's modules run (vehicle.deployment process;
// docs/fleet.md#one-process-per-vehicle). Each component keeps its loop,
// rate, priorities, deadlines, health and timing summary; one that fails
// stops the process, whose supervisor restarts the vehicle. With --record the
// recorder runs beside them, its samples by intra-process delivery.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <thread>

#include "common/cli.hpp"
#include "recorder/record.hpp"
#include "vehicle/nodes.hpp"

constexpr const char* kUsage =
    "  --record DIR     the recorder too, as a thread of this process: DIR/recording.mcap and\n"
    "                   DIR/summary.json (quad-recorder's --topics and --no-mcap apply)\n"
    "  --record-set KEY=VALUE   a profile key for the recorder's thread alone (repeatable;\n"
    "                   e.g. its priorities runtime.rt_priority, runtime.dds_priority)\n"
    "Runs plant, sensors, estimator (estimator.kind ekf), observer, trajectory, position and attitude\n"
    "as threads of this process on one participant; the probe and any standby stay processes of their\n"
    "own. Under DDS-Security: the access table's 'vehicle' identity (the recorder's: 'recorder').";

namespace quad::dds {

static std::vector<const Component*> components_of(const Profile& p) {
  std::vector<const Component*> c{&nodes::kPlant, &nodes::kSensors};
  if (p.estimator.kind == "ekf") c.push_back(&nodes::kEstimator);
  for (const Component* x : {&nodes::kObserver, &nodes::kTrajectory, &nodes::kPosition, &nodes::kAttitude}) c.push_back(x);
  return c;
}

static int fly_vehicle(const NodeOptions& options, const recorder::BesideOptions& recording) {
  const Profile& p = options.profile;
  const std::string name = p.vehicle.name.empty() ? "vehicle" : p.vehicle.name;
  use_thread_log_names(name);
  cli::stop_on_signals();
  // The participant's threads inherit this thread's DDS priority (docs/realtime.md#scheduling);
  // each component's loop and housekeeping threads take their own in Node::start.
  const std::string warning = apply_realtime(
      {p.runtime.realtime, thread_priorities(p.runtime).dds, p.runtime.wake_latency_us, p.runtime.thread_stack_kib});
  if (!warning.empty()) spdlog::warn("{}", warning);
  RuntimeConfig rc = runtime_config(p, "quad-vehicle-" + name);
  // Under DDS-Security: the `vehicle` row, every flying component's grants (docs/security.md#a-fleet).
  rc.security = security_config(p, "vehicle");
  auto runtime = std::make_shared<Runtime>(rc);
  const std::vector<const Component*> components = components_of(p);
  spdlog::info("domain {}, QoS {}: {} components on one participant", runtime->domain_id(), runtime->qos_file(),
               components.size());
  std::vector<int> codes(components.size() + 1, 0);
  std::vector<std::thread> threads;
  // First: its readers exist before the components publish.
  if (recording.enabled) threads.push_back(recorder::record_beside(options, recording, runtime, &codes.back()));
  for (size_t i = 0; i < components.size(); ++i) {
    const Component& c = *components[i];
    NodeOptions own = options;
    own.profile.runtime.instance = c.name;
    threads.push_back(vehicle_component_thread(c.name, [&c, own, runtime] {
      Node node(c.name, own, runtime);
      return c.run(node);
    }, &codes[i]));
  }
  for (std::thread& t : threads) t.join();
  return *std::max_element(codes.begin(), codes.end());
}

}  // namespace quad::dds

int main(int argc, char** argv) {
  quad::recorder::BesideOptions recording;  // the recorder's options, taken before the common parser
  std::vector<char*> args = quad::recorder::take_beside_args(argc, argv, &recording);
  const quad::dds::NodeOptions options = quad::dds::parse_node_args(static_cast<int>(args.size()), args.data(), "quad-vehicle", kUsage);
  const std::string bad = quad::recorder::check_beside(recording, options.profile);  // exits 2 before anything starts
  if (!bad.empty()) {
    std::fprintf(stderr, "quad-vehicle: %s\n", bad.c_str());
    return 2;
  }
  return quad::dds::run_guarded([&] { return quad::dds::fly_vehicle(options, recording); });
}
