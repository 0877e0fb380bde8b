// One controller table per loop (Crazyflie's controller table, ros2_control's
// switching): each law's name, description and factory, and the switch that
// both the attitude and the position controller use. A request (law, form) or
// a gain change is validated at once and applied at the start of the next
// tick, where the controller seeds its bumpless offset. Pure core: every law
// is built once in configure(), nothing is allocated per tick.
#pragma once
#include <array>
#include <memory>
#include <string>

#include "config.hpp"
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

template <typename Law> struct LawEntry {
  const char* name;         // one of kLawNames, in its order
  const char* description;  // with the paper's equation
  std::unique_ptr<Law> (*make)();
};

template <typename Law> using LawTable = std::array<LawEntry<Law>, kLawNames.size()>;

template <typename Law> class LawSwitch {
 public:
  // loop: "attitude" | "position" (messages, the profile key controller.<loop>);
  // gains_prefix: "gains.attitude." | "gains.position." (short gain names).
  LawSwitch(const LawTable<Law>& table, const char* loop, const char* gains_prefix)
      : table_(table), loop_(loop), gains_prefix_(gains_prefix) {}

  // Builds every law once and selects `initial`; ConfigError for an unknown law.
  void configure(const Profile& profile, const std::string& initial) {
    profile_ = profile;
    for (size_t i = 0; i < table_.size(); ++i) laws_[i] = table_[i].make();
    active_ = index_of(initial);
    if (active_ < 0) throw ConfigError("controller." + std::string(loop_) + ": unknown law '" + initial + "'");
    form_ = profile.controller.form == "paper" ? LawForm::kPaper : LawForm::kPractical;
    use_observer_ = profile.controller.observer;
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

  // Sets a gain of this loop's profile (short "tau1" or a full key) exactly and
  // reconfigures the laws at the next tick, bumpless. False + reason on error.
  bool set_gain(const std::string& key, double value, std::string* reason) {
    if (!set_gain_key(profile_, gains_prefix_, key, value, reason)) return false;
    pending_ = active_;
    pending_form_ = form_;
    return true;
  }

  // At the start of a tick: applies a pending request. True when it did (the
  // active law is then freshly reset; the caller seeds its bumpless offset).
  bool apply_pending() {
    if (pending_ < 0) return false;
    const bool reconfigure = form_ != pending_form_ || pending_ == active_;
    form_ = pending_form_;
    if (reconfigure) configure_laws();
    active_ = pending_;
    laws_[active_]->reset();
    pending_ = -1;
    return true;
  }

  void reset_all() {
    for (auto& law : laws_) law->reset();
    cancel();
  }
  void cancel() { pending_ = -1; }

  Law& active() { return *laws_[active_]; }
  const char* active_law() const { return table_[active_].name; }
  LawForm form() const { return form_; }
  const Profile& profile() const { return profile_; }

 private:
  int index_of(const std::string& name) const {
    for (size_t i = 0; i < table_.size(); ++i)
      if (name == table_[i].name) return static_cast<int>(i);
    return -1;
  }
  void configure_laws() {
    for (auto& law : laws_) law->configure(profile_, form_, use_observer_);
  }

  const LawTable<Law>& table_;
  const char* loop_;
  const char* gains_prefix_;
  Profile profile_;
  std::array<std::unique_ptr<Law>, kLawNames.size()> laws_;
  int active_ = 0, pending_ = -1;
  LawForm form_ = LawForm::kPractical, pending_form_ = LawForm::kPractical;
  bool use_observer_ = true;
};

}  // namespace quad
