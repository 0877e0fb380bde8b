// A controller's side of quad/control/select and quad/control/status
// (docs/fault-tolerance.md#swapping-laws): requests are validated by the controller core
// and applied at the start of the next tick; the outcome is reported back.
#pragma once
#include <cmath>
#include <functional>
#include <string>

#include "node.hpp"

namespace quad::dds {

constexpr double kControlStatusHz = 10.0;  // quad/control/status from each controller
// The trajectory's, and at once after each request: a third writer at 10 Hz
// would crowd the controllers' statuses out of a rate-capped live view.
constexpr double kTrajectoryStatusHz = 1.0;

class ControlLink {
 public:
  // apply(request, &reason) -> accepted?  (validates law/form/gains; changes nothing on reject)
  using Apply = std::function<bool(const ::quad::ControlSelect&, std::string*)>;

  ControlLink(Node& node, const char* controller, Apply apply)
      : node_(node), controller_(controller), apply_(std::move(apply)) {
    select_ = node.runtime().make_reader<::quad::ControlSelect>(topics::kControlSelect);
    select_->enable_queue(32);  // every request, even two within one tick
    status_ = node.runtime().make_writer<::quad::ControlStatus>(topics::kControlStatus);
    started_ns_ = monotonic_ns();
    msg_.controller(controller);
    msg_.instance(node.instance());
  }
  ~ControlLink() {
    node_.runtime().destroy(select_);
    node_.runtime().destroy(status_);
  }

  // Call at the start of a tick; returns true when a request was accepted.
  bool poll(double sim_time) {
    bool accepted = false;
    select_->drain([&](const ::quad::ControlSelect& r, int64_t) { accepted |= handle(r, sim_time); });
    return accepted;
  }

 private:
  bool handle(const ::quad::ControlSelect& request, double sim_time) {
    request_ = request;
    // Transient-local history may replay requests made before this process started.
    if (request_.hdr().stamp_ns() < started_ns_) return false;
    if (request_.target().to_string() != controller_) return false;
    if (request_.instance().size() != 0 && request_.instance().to_string() != node_.instance()) return false;
    std::string reason;
    const bool ok = apply_(request_, &reason);
    msg_.last_request_id(request_.request_id());
    msg_.last_request_ok(ok);
    msg_.last_result(reason.substr(0, 127));
    char text[96];
    std::snprintf(text, sizeof text, "%s request %u: %.60s", ok ? "accepted" : "rejected", request_.request_id(), reason.c_str());
    node_.events().push(sim_time, text);
    publish(sim_time);
    return ok;
  }

 public:
  // The controller's state, published (call at quad/control/status's rate).
  template <typename Controller> void publish_state(double sim_time, const Controller& ctrl, uint32_t strength, bool ready) {
    active_law_ = ctrl.active_law();
    form_ = to_string(ctrl.form());
    strength_ = strength;
    ready_ = ready;
    publish(sim_time);
  }
  // A component with modes and no law table (the trajectory: "mission" | "hold").
  void publish_mode(double sim_time, const char* mode, bool ready) {
    active_law_ = mode;
    form_ = "";
    strength_ = 0;
    ready_ = ready;
    publish(sim_time);
  }

 private:
  void publish(double sim_time) {  // the last state set, and the last request's outcome
    msg_.active_law(active_law_);
    msg_.form(form_);
    msg_.ownership_strength(strength_);
    msg_.ready(ready_);
    status_->publish(msg_, sim_time);
  }

 private:
  Node& node_;
  std::string controller_;
  Apply apply_;
  std::unique_ptr<Reader<::quad::ControlSelect>> select_;
  std::unique_ptr<Writer<::quad::ControlStatus>> status_;
  ::quad::ControlSelect request_;
  ::quad::ControlStatus msg_;
  int64_t started_ns_ = 0;
  const char* active_law_ = "";
  const char* form_ = "";
  uint32_t strength_ = 0;
  bool ready_ = false;
};

// Applies a select request to a controller core (AttitudeController or
// PositionController): every gain is validated together on a copy of
// `gains`, the profile with the gains set so far, so a rejected request
// changes nothing; then law/form, the gains and ownership strength.
// `gains_prefix` is "gains.attitude." or "gains.position.".
template <typename Controller, typename Output>
bool apply_select(Controller& ctrl, const char* gains_prefix, const ::quad::ControlSelect& req, Output& writer,
                  uint32_t& strength, Profile& gains, std::string* reason) {
  std::string why;
  const std::string law = req.law().to_string(), form = req.form().to_string();
  Profile next = gains;
  for (const auto& prm : req.parameters())
    if (!set_gain_key(next, gains_prefix, prm.key().to_string(), prm.value(), reason)) return false;
  if ((!law.empty() || !form.empty()) && !ctrl.request(law, form, &why)) { *reason = why; return false; }
  if (!req.parameters().empty()) {
    ctrl.set_law_params(Controller::law_params_of(next));
    gains = next;
  }
  if (req.ownership_strength() > 0) {
    strength = req.ownership_strength();
    writer.set_ownership_strength(strength);
  }
  *reason = (law.empty() ? std::string("kept ") + ctrl.active_law() : "switching to " + law) +
            (req.parameters().empty() ? "" : ", gains updated") +
            (req.ownership_strength() > 0 ? ", strength " + std::to_string(strength) : "");
  return true;
}

// A controller node's side of the bus: its output on the exclusive topic
// (runtime.ownership_strength, held back during a launched standby's grace)
// and on the SHARED diagnostic copy at rates.diag_hz, its control link
// (swaps and gains, applied to `ctrl`; quad/control/status at kControlStatusHz).
// `loop`: "attitude" | "position" (the link's name, the gains' prefix).
template <typename Out, typename Controller> class ControllerPort {
 public:
  ControllerPort(Node& node, const char* loop, const TopicSpec& exclusive, const TopicSpec& diag, double loop_hz,
                 Controller& ctrl)
      : node_(node), ctrl_(ctrl), gains_(node.profile()), prefix_(std::string("gains.") + loop + "."),
        strength_(static_cast<uint32_t>(node.profile().runtime.ownership_strength)),
        grace_(node.standby_grace(strength_)),
        writer_(node.output<Out>(exclusive, {node.profile().runtime.ownership_strength})),
        diag_(node.output<Out>(diag, {}, false)),
        link_(node, loop, [this](const ::quad::ControlSelect& req, std::string* reason) {
          return apply_select(ctrl_, prefix_.c_str(), req, writer_, strength_, gains_, reason);
        }),
        diag_rate_(loop_hz, node.profile().rates.diag_hz), status_rate_(loop_hz, kControlStatusHz) {
    out_.instance(node.instance());
  }

  // At the start of a tick: requests applied, the status published at its rate.
  void poll(double sim_time, bool ready) {
    link_.poll(sim_time);
    if (status_rate_.tick()) link_.publish_state(sim_time, ctrl_, strength_, ready);
  }
  // The message to fill (its instance set) and its publication.
  Out& message() { return out_; }
  void publish(double sim_time, int64_t source_stamp_ns) {
    out_.source_stamp_ns(source_stamp_ns);
    out_.law(ctrl_.active_law());
    if (!grace_.holding(monotonic_ns, strength_)) writer_.publish(out_, sim_time);
    if (diag_rate_.tick()) diag_.publish(out_, sim_time);
  }

 private:
  Node& node_;
  Controller& ctrl_;
  Profile gains_;  // the profile with the gains set in flight so far
  std::string prefix_;
  uint32_t strength_;
  StandbyGrace grace_;
  Writer<Out>& writer_;
  Writer<Out>& diag_;
  ControlLink link_;
  RateDivider diag_rate_, status_rate_;
  Out out_;
};

}  // namespace quad::dds
