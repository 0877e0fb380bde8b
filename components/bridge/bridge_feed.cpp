// quad-bridge's DDS side (bridge_feed.hpp).
#include "bridge_feed.hpp"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstring>

#include "cdr/cdr.hpp"
#include "idl_text.hpp"
#include "recorder/recording.hpp"

namespace quad::bridge {

namespace {

// The typed quad/control/select a client's request becomes (as quadctl's).
::quad::ControlSelect to_message(const SelectRequest& r) {
  ::quad::ControlSelect m;
  m.request_id(r.request_id);
  m.target(r.target);
  m.instance(r.instance);
  m.law(r.law);
  m.form(r.form);
  for (const auto& [key, value] : r.parameters) {
    ::quad::Parameter p;
    p.key(key);
    p.value(value);
    m.parameters().push_back(p);
  }
  return m;
}

SelectRequest from_message(const ::quad::ControlSelect& m) {
  SelectRequest r;
  r.request_id = m.request_id();
  r.target = m.target().to_string();
  for (const auto& p : m.parameters()) r.parameters.emplace_back(p.key().to_string(), p.value());
  return r;
}



// The 1 kHz streams in batches (as the recorder's): one wake-up of the
// receive thread for several samples. On this VM a wake-up costs more than
// the sample; kBatchMs bounds what it adds to a sample's age (0 / 4 / 8 ms:
// bridge CPU 5.2 / 4.8 / 4.4 % of a core, no client).
constexpr double kBatchMs = 8.0;

}  // namespace

Feed::Feed(dds::Runtime& raw, dds::Runtime& typed, const Profile& profile, Store& store, double rate_cap_hz)
    : raw_(raw), typed_(typed), store_(store), topics_(recorder::flight_topics(profile.estimator.kind == "ekf")),
      batching_(static_cast<int64_t>(kBatchMs * 1e6)) {
  // A client gets a channel's newest sample at the cap: of a 1 kHz stream
  // at 50 Hz, 19 in 20 were received only to be dropped. At twice the cap
  // the newest is at most half a cap period old when it goes.
  const int every = rate_cap_hz > 0.0 ? static_cast<int>(std::floor(profile.rates.plant_hz / (2.0 * rate_cap_hz))) : 1;
  if (every > 1) stream_decimation_ = {every, static_cast<int64_t>(std::llround(1e6 / profile.rates.plant_hz)), 0};
  for (size_t i = 0; i < topics_.size(); ++i)
    channels_.push_back({static_cast<uint32_t>(i + 1), raw_.topic_name(topics_[i]->name), "cdr", topics_[i]->type_name, kIdlText, "omgidl"});
  channels_.push_back({static_cast<uint32_t>(topics_.size() + 1), "bridge/live", "json", "quad.bridge.Live", LiveView::schema(), "jsonschema"});
  store_.samples.resize(topics_.size());
  store_.watchers.assign(topics_.size(), 0);
  always_.assign(topics_.size(), false);
  readers_.resize(topics_.size());
  decoded_.assign(topics_.size(), 0);
  for (size_t i = 0; i < topics_.size(); ++i) {
    const dds::TopicSpec* t = topics_[i];
    store_.samples[i].bytes.resize(dds::max_serialized_size(*t));
    always_[i] = t == &topics::kTrueState || t == &topics::kReference || t == &topics::kAttitudeSetpoint ||
                 t == &topics::kHealth || t == &topics::kControlStatus || t == &topics::kControlSelect;
  }
  update_readers();
  select_writer_ = typed_.make_writer<::quad::ControlSelect>(topics::kControlSelect);
}

Feed::~Feed() {
  readers_.clear();
  typed_.destroy(select_writer_);
}

void Feed::update_readers() {
  for (size_t i = 0; i < topics_.size(); ++i) {
    const dds::TopicSpec* t = topics_[i];
    const bool wanted = always_[i] || store_.watchers[i] > 0;
    if (wanted && !readers_[i]) {
      const bool stream = t->deadline_ns == topics::kStreamDeadlineNs;
      // An exclusive topic's owner is chosen from every sample (failover): read whole,
      // in batches. A decimated one comes a sample per plant tick selected, every topic at once.
      const bool decimated = stream && !t->exclusive && stream_decimation_.take_every > 1;
      readers_[i] = std::make_unique<dds::RawReader>(raw_, raw_.topic_name(t->name), t->type_name, dds::max_serialized_size(*t),
                                                     raw_.reader_qos(t->reader_profile), 256,
                                                     stream && !decimated ? &batching_ : nullptr,
                                                     decimated ? stream_decimation_ : dds::ReaderOptions{});
    } else if (!wanted && readers_[i]) {
      readers_[i].reset();
      store_.samples[i].size = 0;  // no stale sample for the next subscriber
    }
  }
}

void Feed::drain() {
  for (size_t i = 0; i < readers_.size(); ++i) {
    const dds::TopicSpec* t = topics_[i];
    if (!readers_[i]) continue;
    readers_[i]->drain([&](const dds::RawReader::Entry& e) {
      ChannelSample& s = store_.samples[i];
      std::memcpy(s.bytes.data(), e.sample.bytes.data(), e.sample.size);
      s.size = e.sample.size;
      s.receive_ns = e.receive_ns;
      ++s.count;
      const uint8_t* b = e.sample.bytes.data();
      const size_t n = e.sample.size;
      auto feed = [&](auto msg) {
        if (!cdr::decode_cdr(b, n, &msg)) { ++store_.undecodable; return; }
        if constexpr (std::is_same_v<decltype(msg), ::quad::ControlSelect>) store_.selects.push_back(from_message(msg));
        else if constexpr (std::is_same_v<decltype(msg), ::quad::ControlStatus>) {
          store_.live.on(msg);
          store_.outcomes.push_back({msg.last_request_id(), msg.controller().to_string(), msg.last_result().to_string(), msg.last_request_ok()});
        } else store_.live.on(msg);
      };
      if (t == &topics::kHealth) feed(::quad::Health{});
      else if (t == &topics::kControlStatus) feed(::quad::ControlStatus{});
      else if (t == &topics::kControlSelect) feed(::quad::ControlSelect{});
    });
  }
  // The plotted streams: their newest sample only, once (decoding 3 kHz
  // would be the bridge's largest cost).
  auto newest = [&](size_t i, auto msg) {
    const ChannelSample& s = store_.samples[i];
    if (s.count == decoded_[i]) return;
    decoded_[i] = s.count;
    if (cdr::decode_cdr(s.bytes.data(), s.size, &msg)) store_.live.on(msg);
  };
  for (size_t i = 0; i < topics_.size(); ++i) {
    if (topics_[i] == &topics::kTrueState) newest(i, ::quad::TrueState{});
    else if (topics_[i] == &topics::kReference) newest(i, ::quad::Reference{});
    else if (topics_[i] == &topics::kAttitudeSetpoint) newest(i, ::quad::AttitudeSetpoint{});
  }
}

void Feed::publish(const SelectRequest& r) {
  ::quad::ControlSelect m = to_message(r);
  if (!select_writer_->publish(m, 0.0)) spdlog::warn("quad/control/select: request {} not written", r.request_id);
  else spdlog::info("published request {}: {} {}{}", r.request_id, r.target, r.law.empty() ? "" : "law " + r.law + " ",
                    r.parameters.empty() ? "" : std::to_string(r.parameters.size()) + " gain(s)");
}

}  // namespace quad::bridge
