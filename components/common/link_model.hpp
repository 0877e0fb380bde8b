// A network link between two hosts (docs/hosts-and-links.md), as netem
// models one: each sample is lost with a probability, else it arrives after
// the one-way delay plus a uniform jitter in [-jitter, +jitter] (netem's
// default distribution), never before it was sent. Jitter reorders samples;
// a best-effort DDS reader then drops one older than the newest it already
// has, and a keep-last reader hands its owner only the newest: so does
// LinkChannel. Pure: the caller passes sim times; seeded, repeatable.
// quadsim's vehicle-ground link (docs/hosts-and-links.md#the-link-in-quadsim) and the parser of netem's
// syntax that the deploy scripts and quadsim share.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "params.hpp"  // LinkParams
#include "random.hpp"

namespace quad {

// netem's syntax, the subset a link needs: "delay 5ms [1ms] loss 1%" (either
// part optional, any order; times in us, ms or s, loss in %). Throws
// std::invalid_argument naming what it could not read.
inline LinkParams parse_netem(const std::string& spec) {
  const auto time_ms = [](const std::string& w) {
    size_t used = 0;
    double v = 0.0;
    try { v = std::stod(w, &used); } catch (const std::exception&) { used = 0; }
    const std::string unit = w.substr(used);
    const double scale = unit == "ms" ? 1.0 : unit == "us" ? 1e-3 : unit == "s" ? 1e3 : -1.0;
    if (used == 0 || scale < 0 || !std::isfinite(v) || v < 0)
      throw std::invalid_argument("netem: expected a time such as 5ms, got '" + w + "'");
    return v * scale;
  };
  std::istringstream in(spec);
  std::vector<std::string> w;
  for (std::string s; in >> s;) w.push_back(s);
  LinkParams p;
  for (size_t i = 0; i < w.size();) {
    if (w[i] == "delay" && i + 1 < w.size()) {
      p.delay_ms = time_ms(w[i + 1]);
      i += 2;
      if (i < w.size() && std::isdigit(static_cast<unsigned char>(w[i][0]))) p.jitter_ms = time_ms(w[i++]);
    } else if (w[i] == "loss" && i + 1 < w.size()) {
      const std::string& v = w[i + 1];
      size_t used = 0;
      double pct = -1.0;
      try { pct = std::stod(v, &used); } catch (const std::exception&) { used = 0; }
      if (used == 0 || v.substr(used) != "%" || !(pct >= 0.0 && pct <= 100.0))
        throw std::invalid_argument("netem: expected a loss such as 1%, got '" + v + "'");
      p.loss_percent = pct;
      i += 2;
    } else {
      throw std::invalid_argument("netem: cannot read '" + w[i] + "' in '" + spec +
                                  "' (expected: delay TIME [JITTER] loss PERCENT%)");
    }
  }
  return p;
}

// One direction of one topic over the link. capacity: samples in flight at
// most (the sender's rate times the longest delay, plus margin); beyond it
// the oldest in flight is dropped and counted as lost.
template <typename T> class LinkChannel {
 public:
  void configure(const LinkParams& params, size_t capacity, uint64_t seed) {
    params_ = params;
    ring_.assign(std::max<size_t>(capacity, 2), Entry{});
    rng_.seed_with(seed);
    head_ = count_ = 0;
    next_seq_ = 1;
    last_delivered_seq_ = 0;
    sent_ = lost_ = stale_ = 0;
  }
  // A change of the link in flight; what is in flight keeps its arrival time.
  void set_params(const LinkParams& params) { params_ = params; }
  void send(double t_send, const T& sample) {
    ++sent_;
    const uint64_t seq = next_seq_++;
    if (params_.loss_percent > 0.0 && rng_.uniform01() * 100.0 < params_.loss_percent) {
      ++lost_;
      return;
    }
    double delay_ms = params_.delay_ms;
    if (params_.jitter_ms > 0.0) delay_ms += (2.0 * rng_.uniform01() - 1.0) * params_.jitter_ms;
    if (count_ == ring_.size()) {  // full: the oldest in flight is lost
      if (ring_[head_].in_flight) ++lost_;
      head_ = (head_ + 1) % ring_.size();
      --count_;
    }
    ring_[(head_ + count_) % ring_.size()] = Entry{seq, t_send + std::max(0.0, delay_ms) * 1e-3, sample, true};
    ++count_;
  }
  // The newest sample that has arrived by t_now and is newer than the last one
  // delivered: true and *out set; false when nothing new arrived.
  bool receive(double t_now, T* out) {
    const Entry* newest = nullptr;
    for (size_t i = 0; i < count_; ++i) {
      Entry& e = ring_[(head_ + i) % ring_.size()];
      if (!e.in_flight || e.arrival > t_now) continue;
      e.in_flight = false;
      if (e.seq <= last_delivered_seq_) {
        ++stale_;  // overtaken by a newer sample: a best-effort reader drops it
        continue;
      }
      if (newest && newest->seq > e.seq) ++stale_;
      else {
        if (newest) ++stale_;
        newest = &e;
      }
    }
    while (count_ > 0 && !ring_[head_].in_flight) {  // retire the arrived prefix
      head_ = (head_ + 1) % ring_.size();
      --count_;
    }
    if (!newest) return false;
    last_delivered_seq_ = newest->seq;
    *out = newest->sample;
    return true;
  }
  uint64_t sent() const { return sent_; }
  uint64_t lost() const { return lost_; }
  // Arrived but never handed on: reordered behind a newer one, or superseded
  // within one receive (a keep-last reader keeps the newest).
  uint64_t superseded() const { return stale_; }

 private:
  struct Entry {
    uint64_t seq = 0;
    double arrival = 0.0;  // sim time [s]
    T sample{};
    bool in_flight = false;
  };
  LinkParams params_;
  std::vector<Entry> ring_;
  Random rng_;
  size_t head_ = 0, count_ = 0;
  uint64_t next_seq_ = 1, last_delivered_seq_ = 0;
  uint64_t sent_ = 0, lost_ = 0, stale_ = 0;
};

// One direction of a real link, per packet (the netns deployment's link
// emulator, tools/link/quad_link.cpp, docs/hosts-and-links.md#two-hosts-in-network-namespaces): each packet is
// dropped with the loss probability, or while the link is cut, else released
// after the delay plus a uniform jitter in [-jitter, +jitter] (netem's default;
// jitter reorders), never before it came. Pure: the caller passes the times.
class PacketLink {
 public:
  struct Verdict {
    bool drop = false;
    int64_t release_ns = 0;  // when to let it through (monotonic) [ns]
  };
  explicit PacketLink(uint64_t seed = 1) : rng_(seed) {}
  void set_params(const LinkParams& params) { params_ = params; }
  void set_cut(bool cut) { cut_ = cut; }
  const LinkParams& params() const { return params_; }
  bool cut() const { return cut_; }
  Verdict decide(int64_t now_ns) {
    ++seen_;
    Verdict v;
    if (cut_ || (params_.loss_percent > 0.0 && rng_.uniform01() * 100.0 < params_.loss_percent)) {
      ++dropped_;
      v.drop = true;
      return v;
    }
    double delay_ms = params_.delay_ms;
    if (params_.jitter_ms > 0.0) delay_ms += (2.0 * rng_.uniform01() - 1.0) * params_.jitter_ms;
    v.release_ns = now_ns + static_cast<int64_t>(std::max(0.0, delay_ms) * 1e6);
    return v;
  }
  uint64_t seen() const { return seen_; }
  uint64_t dropped() const { return dropped_; }

 private:
  LinkParams params_;
  Random rng_;
  bool cut_ = false;
  uint64_t seen_ = 0, dropped_ = 0;
};

}  // namespace quad
