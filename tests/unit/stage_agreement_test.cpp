// quadsim and a distributed run differ only in transport and timing: the
// stages a node runs, fed what its readers deliver (the upstream node's
// message, through CDR bytes and the conversions, in the order quadsim makes
// them), give quadsim's outputs bit for bit.
#include <catch2/catch.hpp>

#include "common/config.hpp"
#include "cdr/cdr.hpp"
#include "msgs/convert.hpp"
#include "sim/simulation.hpp"

using namespace quad;

namespace {

// What a reader delivers: the writer's message as bytes and back.
template <typename T> T transported(const T& msg) {
  uint8_t bytes[4096];
  const size_t n = cdr::encode_cdr(msg, bytes, sizeof bytes);
  REQUIRE(n > 0);
  T out;
  REQUIRE(cdr::decode_cdr(bytes, n, &out));
  return out;
}
template <typename T> void stamp(T* msg, double sim_time) { msg->hdr().sim_time(sim_time); }

bool same(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return a.size() == b.size() && (a.array() == b.array()).all(); }
bool same(const RigidState& a, const RigidState& b) {
  return same(a.position, b.position) && same(a.velocity, b.velocity) && same(a.attitude, b.attitude) &&
         same(a.euler_rates, b.euler_rates);
}

// The chain of nodes, each with its stage, driven from quadsim's tick records.
// (A second set of stages: the nodes' own, each fed only what its readers deliver.)
struct NodeChain {
  sim::Stages stages;
  plant::PlantStage& plant = stages.plant;
  sensors::SensorsStage& sensors = stages.sensors;
  estimator::EstimatorStage& estimator = stages.estimator;
  observer::ObserverStage& observer = stages.observer;
  trajectory::TrajectoryStage& trajectory = stages.trajectory;
  position::PositionStage& position = stages.position;
  attitude::AttitudeStage& attitude = stages.attitude;
  MeasuredState meas;  // the newest measured_state, as each reader holds it
  DisturbanceEstimate est;
  Reference ref;
  AttitudeSetpoint sp;
  double sp_seen = -1.0;
  long compared[6] = {};  // truth, measurement, estimate, reference, setpoint, command

  explicit NodeChain(const Profile& p) : stages(p) {}

  void tick(const sim::TickRecord& r) {
    const double t = r.t;
    const plant::EnvironmentSample env = plant.environment(t);
    const plant::TruthSample truth = plant.truth(env);
    CHECK(same(truth.state, r.truth.state));  // the plant node's true_state of t
    ++compared[0];
    TrueState ts;
    msgs::to_msg(truth, &ts);
    ts = transported(ts);
    if (r.fresh_measurement) measure(t, ts, r);
    if (r.fresh_estimate) {
      msgs::to_msg(observer.step(t, msgs::rigid_state_of(meas)), &est);
      est = transported(est);
      CHECK(same(msgs::estimate_of(est), r.disturbance_hat));
      ++compared[2];
    }
    if (r.fresh_reference) {
      msgs::to_msg(trajectory.step(t), &ref);
      stamp(&ref, t);
      ref = transported(ref);
      CHECK(same(msgs::reference_of(ref).position, r.reference.position));
      ++compared[3];
    }
    if (r.fresh_setpoint) {
      position.offer_reference(t, msgs::reference_of(ref));
      msgs::to_msg(position.step(t, msgs::rigid_state_of(meas), msgs::estimate_of(est).head<3>()), &sp);
      stamp(&sp, t);
      sp = transported(sp);
      CHECK(same(msgs::setpoint_of(sp).attitude, r.setpoint.attitude));
      CHECK(msgs::setpoint_of(sp).thrust_u1 == r.setpoint.thrust_u1);
      ++compared[4];
    }
    if (r.command_arrived) {
      const bool sp_fresh = sp.hdr().sim_time() != sp_seen;
      sp_seen = sp.hdr().sim_time();
      ActuatorCmd cmd;
      msgs::to_msg(attitude.step(t, msgs::rigid_state_of(meas), msgs::setpoint_of(sp), sp_fresh,
                                 msgs::estimate_of(est).tail<3>()), &cmd);
      cmd = transported(cmd);
      CHECK(same(msgs::rotor_speeds_of(cmd), r.command.mix.rotor_speed));
      ++compared[5];
      plant.command(t, true, msgs::rotor_speeds_of(cmd), "attitude");
      observer.offer_command(t, msgs::rotor_speeds_of(cmd), msgs::achieved_wrench_of(cmd));
    } else {
      plant.command(t, false, Vector4::Zero());
    }
    plant.advance(env);
  }

  // The sensors node on true_state, and with the estimator the estimator node on its IMU and poses.
  void measure(double t, const TrueState& ts, const sim::TickRecord& r) {
    const sensors::Measurement& m = sensors.step(t, msgs::rigid_state_of(ts), msgs::vector_of<3>(ts.acceleration()));
    if (!sensors.estimated()) {
      msgs::to_msg(m, &meas);
    } else {
      sensors::MocapSample s;
      while (sensors.next_pose(t, &s)) {
        MocapPose pose;
        msgs::to_msg(s, &pose);
        estimator.pose(t, msgs::mocap_of(transported(pose)));
      }
      Imu imu;
      msgs::to_msg(m, &imu);
      stamp(&imu, t);
      REQUIRE(estimator.imu(t, msgs::imu_sample_of(transported(imu))));
      msgs::to_msg(estimator.output(), &meas);
    }
    stamp(&meas, t);
    meas = transported(meas);
    CHECK(same(msgs::rigid_state_of(meas), r.measured.state));
    ++compared[1];
  }
};

void check_agreement(const std::vector<std::string>& sets) {
  const Profile p = load_profile("", sets);
  NodeChain chain(p);
  sim::Simulation(p).run([&](const sim::TickRecord& r) { chain.tick(r); });
  INFO("compared truth, measurement, estimate, reference, setpoint, command: "
       << chain.compared[0] << " " << chain.compared[1] << " " << chain.compared[2] << " " << chain.compared[3] << " "
       << chain.compared[4] << " " << chain.compared[5]);
  for (long n : chain.compared) CHECK(n > 100);
}

}  // namespace

TEST_CASE("stages: the nodes' stages on transported messages fly quadsim's figure8 bit for bit") {
  check_agreement({"scenario.name=figure8", "scenario.duration_s=14"});
}

TEST_CASE("stages: the same with the estimator in the loop (sensors -> IMU and poses -> estimator)") {
  check_agreement({"scenario.name=figure8", "scenario.duration_s=12", "estimator.kind=ekf"});
}

TEST_CASE("stages: the same with a swap and a gust (paper form, ntsmc)") {
  check_agreement({"scenario.name=square", "scenario.duration_s=12", "controller.form=paper", "controller.attitude=ntsmc"});
}
