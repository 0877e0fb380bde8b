// quad-fleet's link to one vehicle, as a ground station has one per vehicle:
// its own participant (under --secure the identity NAME.fleet), its
// true_state at fleet.monitor_hz filtered at the plant, and the hold requests
// to its trajectory with their answers (docs/fleet.md#separation-failsafe).
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "common/dynamics.hpp"
#include "common/params.hpp"
#include "dds/runtime.hpp"

namespace quad::fleet {

class VehicleLink {
 public:
  VehicleLink(const Profile& vehicle_profile, double monitor_hz);
  ~VehicleLink();  // the endpoints before the participant
  const std::string& name() const { return name_; }
  // The newest position [m], when a sample came since the last call.
  bool latest_position(Vector3* position_m);
  // Takes the trajectory's answers; true when, after a confirmed hold, it
  // flies its mission again (resumed by hand or restarted): released.
  bool poll_released();
  // A hold request to the vehicle's trajectory.
  void send_hold(uint32_t request_id, int64_t now_ns);
  // The hold sent again when unconfirmed for a second (a sample lost, a
  // trajectory restarting): the same request.
  void resend_unconfirmed(int64_t now_ns);

 private:
  std::string name_;
  std::unique_ptr<dds::Runtime> rt_;
  std::unique_ptr<dds::Reader<::quad::TrueState>> state_;
  std::unique_ptr<dds::Writer<::quad::ControlSelect>> select_;
  std::unique_ptr<dds::Reader<::quad::ControlStatus>> status_;
  ::quad::TrueState sample_;
  uint32_t hold_request_ = 0;  // the hold sent, 0: none
  int64_t sent_ns_ = 0;
  bool heard_ = false, confirmed_ = false;
};

}  // namespace quad::fleet
