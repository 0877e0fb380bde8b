#include "vehicle_link.hpp"

#include <spdlog/spdlog.h>

#include "dds/node.hpp"

namespace quad::fleet {

VehicleLink::VehicleLink(const Profile& vp, double monitor_hz) : name_(vp.vehicle.name) {
  dds::RuntimeConfig rc = dds::runtime_config(vp, "fleet");
  rc.security = dds::security_config(vp, "fleet");
  rt_ = std::make_unique<dds::Runtime>(rc);
  state_ = rt_->make_reader<::quad::TrueState>(dds::topics::kTrueState, dds::decimated_for(vp, monitor_hz, 0));
  select_ = rt_->make_writer<::quad::ControlSelect>(dds::topics::kControlSelect);
  status_ = rt_->make_reader<::quad::ControlStatus>(dds::topics::kControlStatus);
  status_->enable_queue(64);
}

VehicleLink::~VehicleLink() {
  status_.reset();
  select_.reset();
  state_.reset();
}

bool VehicleLink::latest_position(Vector3* p) {
  if (!state_->latest(sample_)) return false;
  if (!heard_) spdlog::info("{}: heard (true_state at sim {:.2f} s)", name_, sample_.hdr().sim_time());
  heard_ = true;
  *p = Vector3(sample_.position()[0], sample_.position()[1], sample_.position()[2]);
  return true;
}

bool VehicleLink::poll_released() {
  bool released = false;
  status_->drain([&](const ::quad::ControlStatus& s, int64_t) {
    if (hold_request_ == 0 || s.controller() != "trajectory") return;
    // Back on the mission after the hold: released (held again while still too close).
    if (confirmed_ && s.active_law() == "mission" && s.last_request_id() != hold_request_) {
      spdlog::info("{}: its trajectory flies the mission again ({})", name_, s.last_request_id() == 0 ? "restarted" : "resumed");
      confirmed_ = false;
      hold_request_ = 0;
      released = true;
      return;
    }
    if (confirmed_ || s.last_request_id() != hold_request_) return;
    confirmed_ = true;
    if (s.last_request_ok()) spdlog::info("{}: {} {}", name_, s.instance().c_str(), s.last_result().c_str());
    else spdlog::warn("{}: the hold was REJECTED: {}", name_, s.last_result().c_str());
  });
  return released;
}

void VehicleLink::send_hold(uint32_t request_id, int64_t now_ns) {
  ::quad::ControlSelect req;
  req.request_id(request_id);
  req.target("trajectory");
  req.law("hold");
  hold_request_ = request_id;
  sent_ns_ = now_ns;
  if (!select_->publish(req, 0.0)) spdlog::warn("{}: the hold request could not be sent", name_);
}

void VehicleLink::resend_unconfirmed(int64_t now_ns) {
  if (hold_request_ != 0 && !confirmed_ && now_ns - sent_ns_ > 1'000'000'000LL) send_hold(hold_request_, now_ns);
}

}  // namespace quad::fleet
