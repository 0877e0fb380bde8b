// One controller table per loop (Crazyflie's controller table, ros2_control's
// switching): each law's name, description and factory, and the switch that
// both the attitude and the position controller use. A request (law, form)
// is validated at once; it and new law parameters (gains the caller has
// validated: common/config.hpp set_gain_key) apply at the start of the next
// tick, where the controller seeds its bumpless offset. Pure core: every law
// is built once in configure(), nothing is allocated per tick.
#pragma once
#include <array>
#include <memory>
#include <string>

#include "params.hpp"
#include "sliding_mode.hpp"  // LawForm

namespace quad {

// The laws every loop offers, in table order (profile keys controller.attitude
// and controller.position, quadsim, quadctl and the error messages use these).
constexpr std::array<const char*, 3> kLawNames{"stntsmc", "ntsmc", "pid"};
inline std::string law_names_text() {  // "stntsmc, ntsmc, pid", for messages
  std::string text;
  for (const char* n : kLawNames) text += (text.empty() ? "" : ", ") + std::string(n);
  return text;
}
inline bool is_law_name(const std::string& name) {
  for (const char* n : kLawNames)
    if (name == n) return true;
  return false;
}

// What a loop's laws are configured with: their own parameters, not the
// whole profile (PX4 style).
struct LawParams {
  VehicleParams vehicle;
  SmcGains smc;               // this loop's sliding-mode gains (gains.attitude | gains.position)
  PidGains pid;               // gains.pid
  PracticalParams practical;  // gains.practical (regularisation, filters, bumpless)
};

inline LawForm law_form(const std::string& form) { return form == "paper" ? LawForm::kPaper : LawForm::kPractical; }

// A loop's laws: their parameters, the one flown first, the form, the observer.
struct LoopLaws {
  LawParams params;
  std::string initial = "stntsmc";  // controller.attitude | controller.position
  LawForm form = LawForm::kPractical;
  bool use_observer = true;         // controller.observer: Delta-hat in the laws
};

template <typename Law> struct LawEntry {
  const char* name;         // one of kLawNames, in its order
  const char* description;  // with the paper's equation
  std::unique_ptr<Law> (*make)();
};

template <typename Law> using LawTable = std::array<LawEntry<Law>, kLawNames.size()>;

template <typename Law> class LawSwitch {
 public:
  // loop: "attitude" | "position" (messages, the profile key controller.<loop>).
  LawSwitch(const LawTable<Law>& table, const char* loop) : table_(table), loop_(loop) {}

  // Builds every law once and selects `initial`; ConfigError for an unknown law.
  void configure(const LoopLaws& laws) {
    params_ = laws.params;
    for (size_t i = 0; i < table_.size(); ++i) laws_[i] = table_[i].make();
    active_ = index_of(laws.initial);
    if (active_ < 0) throw ConfigError("controller." + std::string(loop_) + ": unknown law '" + laws.initial + "'");
    form_ = laws.form;
    use_observer_ = laws.use_observer;
    configure_laws();
    cancel();
  }

  // Switches law and/or form (empty: keep) at the next tick. False + reason for an unknown one.
  bool request(const std::string& law, const std::string& form, std::string* reason) {
    const int idx = law.empty() ? active_ : index_of(law);
    if (idx < 0) {
      if (reason) *reason = "unknown " + std::string(loop_) + " law '" + law + "' (" + law_names_text() + ")";
      return false;
    }
    LawForm f = form_;
    if (form == "paper") f = LawForm::kPaper;
    else if (form == "practical") f = LawForm::kPractical;
    else if (!form.empty()) {
      if (reason) *reason = "unknown form '" + form + "' (paper, practical)";
      return false;
    }
    pending_ = idx;
    pending_form_ = f;
    if (reason) *reason = std::string("switching to ") + table_[idx].name + " (" + to_string(f) + ")";
    return true;
  }

  // New parameters (validated gains), applied at the next tick, bumpless.
  void set_params(const LawParams& params) {
    params_ = params;
    reconfigure_ = true;
    if (pending_ < 0) {
      pending_ = active_;
      pending_form_ = form_;
    }
  }

  // At the start of a tick: applies a pending request. True when it did (the
  // active law is then freshly reset; the caller seeds its bumpless offset).
  bool apply_pending() {
    if (pending_ < 0) return false;
    const bool reconfigure = reconfigure_ || form_ != pending_form_;
    form_ = pending_form_;
    if (reconfigure) configure_laws();
    reconfigure_ = false;
    active_ = pending_;
    laws_[active_]->reset();
    pending_ = -1;
    return true;
  }

  void reset_all() {
    for (auto& law : laws_) law->reset();
    cancel();
  }
  void cancel() {
    pending_ = -1;
    reconfigure_ = false;
  }

  Law& active() { return *laws_[active_]; }
  const char* active_law() const { return table_[active_].name; }
  LawForm form() const { return form_; }
  const LawParams& params() const { return params_; }

 private:
  int index_of(const std::string& name) const {
    for (size_t i = 0; i < table_.size(); ++i)
      if (name == table_[i].name) return static_cast<int>(i);
    return -1;
  }
  void configure_laws() {
    for (auto& law : laws_) law->configure(params_, form_, use_observer_);
  }

  const LawTable<Law>& table_;
  const char* loop_;
  LawParams params_;
  std::array<std::unique_ptr<Law>, kLawNames.size()> laws_;
  int active_ = 0, pending_ = -1;
  LawForm form_ = LawForm::kPractical, pending_form_ = LawForm::kPractical;
  bool use_observer_ = true;
  bool reconfigure_ = false;  // new parameters pending
};

}  // namespace quad
