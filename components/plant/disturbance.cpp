#include "disturbance.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace quad::plant {

void DisturbanceProfile::add(const DisturbanceTerm& term) {
  if (count_ >= kMaxTerms) throw std::invalid_argument("disturbance: too many terms");
  if (term.channel < 0 || term.channel > 5) throw std::invalid_argument("disturbance: bad channel");
  terms_[count_++] = term;
}

namespace {
// Every term at t, a sine's value sin(omega t + phase) from `sine(i)`.
template <typename Sine>
Vector6 sum_terms(const std::array<DisturbanceTerm, DisturbanceProfile::kMaxTerms>& terms, int count, double t, Sine&& sine) {
  Vector6 d = Vector6::Zero();
  for (int i = 0; i < count; ++i) {
    const auto& term = terms[i];
    switch (term.kind) {
      case DisturbanceTerm::Kind::kConstant: d[term.channel] += term.amplitude; break;
      case DisturbanceTerm::Kind::kStep:
        if (t >= term.param) d[term.channel] += term.amplitude;
        break;
      case DisturbanceTerm::Kind::kSine: d[term.channel] += term.amplitude * sine(i); break;
    }
  }
  return d;
}
}  // namespace

Vector6 DisturbanceProfile::at(double t) const {
  return sum_terms(terms_, count_, t, [&](int i) { return std::sin(terms_[i].param * t + terms_[i].phase); });
}

void DisturbanceProfile::set_period(double period_s) {
  period_s_ = period_s;
  steps_left_ = 0;
  for (int i = 0; i < count_; ++i) {
    osc_[i].sin_step = std::sin(terms_[i].param * period_s);
    osc_[i].cos_step = std::cos(terms_[i].param * period_s);
  }
}

Vector6 DisturbanceProfile::next(double t_s) {
  const bool one_period_on = steps_left_ > 0 && std::abs(t_s - last_t_ - period_s_) <= 1e-9 * period_s_;
  steps_left_ = one_period_on ? steps_left_ - 1 : (period_s_ > 0.0 ? kResyncSteps : 0);
  last_t_ = t_s;
  return sum_terms(terms_, count_, t_s, [&](int i) {
    Oscillator& o = osc_[i];
    if (one_period_on) {
      const double s = o.s * o.cos_step + o.c * o.sin_step;
      o.c = o.c * o.cos_step - o.s * o.sin_step;
      o.s = s;
    } else {
      const double arg = terms_[i].param * t_s + terms_[i].phase;
      o.s = std::sin(arg);
      o.c = std::cos(arg);
    }
    return o.s;
  });
}

namespace {
int channel_index(const std::string& name) {
  static const char* names[] = {"x", "y", "z", "phi", "theta", "psi"};
  for (int i = 0; i < 6; ++i)
    if (name == names[i]) return i;
  return -1;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\n") - b + 1);
}
}  // namespace

void DisturbanceProfile::add_from_text(const std::string& text) {
  std::stringstream all(text);
  std::string item;
  while (std::getline(all, item, ';')) {
    item = trim(item);
    if (item.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(item);
    std::string part;
    while (std::getline(ss, part, ':')) f.push_back(trim(part));
    auto bad = [&](const std::string& why) {
      throw std::invalid_argument("disturbance term '" + item + "': " + why +
                                  " (expected channel:kind:amplitude[:time|omega[:phase]])");
    };
    if (f.size() < 3) bad("too few fields");
    DisturbanceTerm t;
    t.channel = channel_index(f[0]);
    if (t.channel < 0) bad("unknown channel '" + f[0] + "' (x,y,z,phi,theta,psi)");
    std::vector<double> nums;
    for (size_t i = 2; i < f.size(); ++i) {
      try {
        size_t pos = 0;
        nums.push_back(std::stod(f[i], &pos));
        if (pos != f[i].size() || !std::isfinite(nums.back())) bad("bad number '" + f[i] + "'");
      } catch (const std::logic_error&) {
        bad("bad number '" + f[i] + "'");
      }
    }
    t.amplitude = nums[0];
    if (f[1] == "const" || f[1] == "constant") {
      t.kind = DisturbanceTerm::Kind::kConstant;
      if (nums.size() != 1) bad("const takes one number");
    } else if (f[1] == "step") {
      t.kind = DisturbanceTerm::Kind::kStep;
      if (nums.size() != 2) bad("step takes amplitude and time");
      t.param = nums[1];
    } else if (f[1] == "sine" || f[1] == "sin" || f[1] == "cos") {
      t.kind = DisturbanceTerm::Kind::kSine;
      if (nums.size() < 2 || nums.size() > 3) bad("sine takes amplitude, omega [, phase]");
      t.param = nums[1];
      t.phase = (nums.size() == 3 ? nums[2] : 0.0) + (f[1] == "cos" ? M_PI / 2 : 0.0);
    } else {
      bad("unknown kind '" + f[1] + "' (const, step, sine, cos)");
    }
    add(t);
  }
}

DisturbanceProfile scenario_disturbance(const std::string& name) {
  DisturbanceProfile p;
  if (name == "square") {
    p.add_from_text(
        "x:step:0.8:15; x:sine:0.4:0.8;  y:step:-0.6:25; y:cos:0.4:0.6;"
        "z:step:-0.8:20; z:sine:0.5:1.2; phi:step:2:12; phi:sine:1.5:2;"
        "theta:step:-2:18; theta:cos:1.5:1.5; psi:step:1:22; psi:sine:0.8:1");
  } else if (name == "figure8") {
    p.add_from_text(
        "x:sine:0.5:0.5; x:step:0.5:20; y:cos:0.5:0.3; y:step:-0.5:30;"
        "z:sine:0.5:0.4; z:step:-0.8:25; phi:sine:1.5:1.2; phi:step:1:15;"
        "theta:cos:1.5:0.9; theta:step:-1:35; psi:sine:0.8:0.6; psi:step:0.5:40");
  }
  return p;  // hover, waypoints: none
}

void RandomDrag::configure(const Vector6& nominal, double kmax_trans, double kmax_rot,
                           double redraw_s, bool enabled, unsigned long seed) {
  nominal_ = nominal;
  current_ = nominal;
  kmax_trans_ = kmax_trans;
  kmax_rot_ = kmax_rot;
  redraw_s_ = redraw_s;
  enabled_ = enabled;
  next_redraw_s_ = 0.0;
  rng_.seed_with(seed * 0x9E3779B97F4A7C15ull + 17);
}

const Vector6& RandomDrag::at(double t) {
  if (!enabled_) return nominal_;
  while (t >= next_redraw_s_) {
    for (int i = 0; i < 6; ++i) current_[i] = nominal_[i] + rng_.uniform01() * (i < 3 ? kmax_trans_ : kmax_rot_);
    next_redraw_s_ += redraw_s_;
  }
  return current_;
}

void configure_environment(const Profile& p, Environment* env) {
  env->disturbance = p.scenario.disturbance ? scenario_disturbance(p.scenario.name) : DisturbanceProfile();
  env->disturbance.add_from_text(p.scenario.extra_disturbance);
  env->disturbance.set_period(1.0 / p.rates.plant_hz);
  const bool random_drag =
      p.scenario.random_drag == "on" || (p.scenario.random_drag == "auto" && p.scenario.name == "figure8");
  env->drag.configure(nominal_drag(p.vehicle), p.scenario.kmax_trans, p.scenario.kmax_rot, p.scenario.drag_redraw_s,
                      random_drag, p.seed);
}

}  // namespace quad::plant
