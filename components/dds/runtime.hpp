// The DDS runtime layer: the only code that includes Fast DDS. A Runtime owns
// one participant built from an XML profile file (deploy/qos/quad_qos.xml is
// the one place QoS is decided) and makes typed writers and readers.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "../common/histogram.hpp"
#include "../common/owner_arbiter.hpp"
#include "clock.hpp"
#include "pi_mutex.hpp"
#include "security.hpp"
#include "stall_log.hpp"
#include "topics.hpp"

namespace quad::dds {

namespace fdds = eprosima::fastdds::dds;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;

struct RuntimeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RuntimeConfig {
  std::string qos_file;                                // XML profiles file
  std::string participant_profile = "quad_participant";
  int domain_id = 0;                                   // callers resolve QUAD_DOMAIN_ID first (domain_id_from_env)
  std::string participant_name = "quad";
  SecurityConfig security;                             // DDS-Security (docs/security.md)
  std::string vehicle;                                 // a fleet's vehicle: its topics under quad/<vehicle>/ (docs/fleet.md)
};

// $ENV when set, else RELATIVE inside the source tree (default files and folders).
std::string env_or_source_path(const char* env, const char* relative);
// Default XML path: $QUAD_QOS_FILE, else deploy/qos/quad_qos.xml of the source tree.
std::string default_qos_file();
// Domain id: QUAD_DOMAIN_ID when set (validated), else `fallback`.
int domain_id_from_env(int fallback);

// Types with an `ownership_strength` field: on exclusive topics the Writer
// stamps its strength there and the Readers choose the owner from it
// (docs/fault-tolerance.md#swapping-laws).
template <typename T, typename = void> struct CarriesStrength : std::false_type {};
template <typename T>
struct CarriesStrength<T, std::void_t<decltype(std::declval<T&>().ownership_strength(uint32_t{}))>> : std::true_type {};

// A stable 64-bit id of the writer of a sample (its instance handle is the writer's GUID).
inline uint64_t writer_id(const fdds::InstanceHandle_t& handle) {
  uint8_t guid[16];
  for (size_t i = 0; i < 16; ++i) guid[i] = static_cast<uint8_t>(handle.value[i]);
  return writer_key(guid, sizeof guid);
}

// Options an endpoint may need beyond its XML profile (failover, section 5).
struct EndpointOptions {
  int ownership_strength = -1;  // >= 0: the writer's strength (exclusive topics: stamped on its samples)
};

// Options a reader may need beyond its XML profile.
struct ReaderOptions {
  // > 1: take the samples of one plant tick in this many only, filtered at the
  // writer (tick_filter.hpp; a 200 Hz consumer of a 1 kHz stream: 5). The
  // reader's deadline scales with it (the stream it sees is N times slower).
  int take_every = 1;
  int64_t tick_us = 0;  // the plant's tick [us] (1e6 / rates.plant_hz)
  int phase = 0;        // the ticks taken: tick % take_every == phase
};

class Runtime;

// One inter-arrival gap over an input's deadline: when it ended, how long [ns].
struct GapEvent {
  int64_t arrival_ns = 0;  // CLOCK_MONOTONIC
  int64_t gap_ns = 0;
};

// Typed writer: stamps the header (seq, stamp_ns, sim_time) and counts
// offered-deadline misses: Fast DDS's where the QoS has a deadline, else our
// own check of the gaps between writes against the topic's documented one.
template <typename T>
class Writer : public fdds::DataWriterListener {
 public:
  ~Writer() override {  // RAII: the entity goes before its listener (this object)
    if (writer_) {
      writer_->set_listener(nullptr);
      publisher_->delete_datawriter(writer_);
    }
  }
  // Publishes `sample` with a fresh header; returns false if the write failed.
  bool publish(T& sample, double sim_time) {
    auto& h = sample.hdr();
    const int64_t now = monotonic_ns();
    h.seq(++seq_);
    h.stamp_ns(now);
    if (deadline_ns_ > 0 && last_write_ns_ > 0 && now - last_write_ns_ > deadline_ns_)
      write_gap_missed_.fetch_add(1, std::memory_order_relaxed);
    last_write_ns_ = now;
    h.sim_time(sim_time);
    if constexpr (CarriesStrength<T>::value)  // exclusive topics only (control/select carries a requested strength)
      if (exclusive_) sample.ownership_strength(strength_.load(std::memory_order_relaxed));
    return writer_->write(&sample);
  }
  uint64_t offered_deadline_missed() const {
    return (dds_deadline_ ? offered_missed_ : write_gap_missed_).load(std::memory_order_relaxed);
  }
  int matched() const { return matched_.load(std::memory_order_relaxed); }
  bool set_ownership_strength(uint32_t strength) {
    fdds::DataWriterQos q = writer_->get_qos();
    q.ownership_strength().value = strength;
    strength_.store(strength, std::memory_order_relaxed);  // what the samples declare from now on
    return writer_->set_qos(q) == ReturnOk();
  }
  uint32_t ownership_strength() const { return strength_.load(std::memory_order_relaxed); }
  fdds::DataWriter* raw() { return writer_; }
  const char* topic_name() const { return topic_name_; }

  void on_offered_deadline_missed(fdds::DataWriter*, const fdds::OfferedDeadlineMissedStatus& s) override {
    offered_missed_.store(s.total_count, std::memory_order_relaxed);
  }
  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    matched_.store(s.current_count, std::memory_order_relaxed);
  }

 private:
  friend class Runtime;
  static ReturnCode_t ReturnOk() { return ReturnCode_t::RETCODE_OK; }
  fdds::Publisher* publisher_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  const char* topic_name_ = "";
  uint64_t seq_ = 0;
  std::atomic<uint32_t> strength_{0};
  bool exclusive_ = false;
  bool dds_deadline_ = false;  // the QoS has a DDS deadline
  int64_t deadline_ns_ = 0, last_write_ns_ = 0;
  std::atomic<uint64_t> offered_missed_{0}, write_gap_missed_{0};
  std::atomic<int> matched_{0};
};

// Fast DDS 2.9.1 re-arms a reader's DEADLINE timer with the time left cut to
// whole milliseconds (DataReaderImpl::deadline_timer_reschedule), so it fires
// at the configured period rounded down to whole ms, minus the re-arm delay.
// The QoS file therefore configures documented + 0.9 ms (3.9 ms for 3 ms):
// this is the documented deadline a configured period stands for (0: none).
inline int64_t effective_deadline_ns(const eprosima::fastrtps::Duration_t& configured) {
  if (configured == eprosima::fastrtps::c_TimeInfinite) return 0;
  const int64_t ns = static_cast<int64_t>(configured.seconds) * 1'000'000'000LL + configured.nanosec;
  return (ns - 1) / 1'000'000 * 1'000'000;  // the time left, just under the period, cut to whole ms
}
// Whether an endpoint's QoS asks Fast DDS to monitor a deadline, and that it
// stands for the topic's documented one (a profile edited out of step with
// topics.hpp is an error, not a silently different contract).
void check_dds_deadline(const TopicSpec& spec, const eprosima::fastrtps::Duration_t& configured, const char* profile);
inline bool has_dds_deadline(const eprosima::fastrtps::Duration_t& configured) {
  return !(configured == eprosima::fastrtps::c_TimeInfinite);
}

// Typed reader: the listener only copies the newest sample into a slot (a
// briefly held mutex, never across a DDS call) and records one-way latency
// (now - stamp_ns) and seq gaps. The component's own loop reads the slot.
template <typename T>
class Reader : public fdds::DataReaderListener {
 public:
  ~Reader() override {
    if (reader_) {
      reader_->set_listener(nullptr);
      subscriber_->delete_datareader(reader_);
    }
  }
  // Newest sample (if any arrived); `fresh` tells whether it is new since the last call.
  bool latest(T& out, bool* fresh = nullptr) {
    std::lock_guard<PiMutex> lock(mutex_);
    if (fresh) *fresh = fresh_;
    fresh_ = false;
    if (!has_sample_) return false;
    out = slot_;
    return true;
  }
  // Whether a sample came since the last latest() / drain(), without taking it.
  bool has_fresh() {
    std::lock_guard<PiMutex> lock(mutex_);
    return fresh_;
  }
  // Waits until a new sample arrives or the absolute monotonic deadline passes.
  bool wait_fresh(int64_t deadline_ns) {
    std::unique_lock<PiMutex> lock(mutex_);
    while (!fresh_) {
      const int64_t now = monotonic_ns();
      if (now >= deadline_ns) return false;
      cv_.wait_for(lock, std::chrono::nanoseconds(deadline_ns - now));
    }
    return true;
  }
  uint64_t received() const { return received_.load(std::memory_order_relaxed); }
  uint64_t lost() const { return lost_.load(std::memory_order_relaxed); }
  // Fast DDS's count (0 where the QoS has no DDS deadline: dds_deadline()).
  uint64_t requested_deadline_missed() const { return requested_missed_.load(std::memory_order_relaxed); }
  bool dds_deadline() const { return dds_deadline_; }
  int matched() const { return matched_.load(std::memory_order_relaxed); }
  int64_t last_arrival_ns() const { return last_arrival_ns_.load(std::memory_order_relaxed); }
  HistogramStats latency() {
    std::lock_guard<PiMutex> lock(mutex_);
    return latency_.stats();
  }
  // Our own deadline check (microsecond-precise, unlike Fast DDS 2.9.1's whole
  // ms): inter-arrival gaps, and how many exceeded the documented deadline.
  HistogramStats gaps() {
    std::lock_guard<PiMutex> lock(mutex_);
    return gaps_.stats();
  }
  uint64_t gap_deadline_missed() const { return gap_missed_.load(std::memory_order_relaxed); }
  // Gaps that begin before t_ns are not checked (the node's start-up: discovery,
  // matching, CPU placement; the deadline contract is the flight's).
  void check_gaps_from(int64_t t_ns) { gap_check_from_ns_.store(t_ns, std::memory_order_relaxed); }
  // Of those, the ones the machine-stall probe explains (the rest are software's).
  uint64_t gap_deadline_missed_machine() const { return gap_missed_machine_.load(std::memory_order_relaxed); }
  // The time past the deadline those misses add up to, by class [ns]: a count
  // weighs a 4 ms gap as much as a 200 ms one; this does not.
  int64_t gap_excess_machine_ns() const { return excess_machine_ns_.load(std::memory_order_relaxed); }
  int64_t gap_excess_software_ns() const { return excess_software_ns_.load(std::memory_order_relaxed); }
  // The first software misses (arrival time CLOCK_MONOTONIC, gap) [ns]: when
  // they happened, to line up with a recording or a trace (the exit summary).
  std::vector<GapEvent> software_gaps() {
    std::lock_guard<PiMutex> lock(mutex_);
    return {software_gaps_.begin(), software_gaps_.begin() + static_cast<long>(n_software_gaps_)};
  }
  int64_t deadline_ns() const { return deadline_ns_; }  // the topic's documented deadline; 0: none
  // Exclusive topics: samples of writers other than the owner (ignored), and owner changes.
  uint64_t not_owner() const { return not_owner_.load(std::memory_order_relaxed); }
  uint64_t owner_changes() {
    std::lock_guard<PiMutex> lock(mutex_);
    return arbiter_.changes();
  }
  fdds::DataReader* raw() { return reader_; }
  const char* topic_name() const { return topic_name_; }

  // Queue mode (recorders, monitors): besides the newest-sample slot, every
  // sample also goes into a fixed ring of `capacity` (allocated here, once);
  // drain() hands them out in arrival order. A full ring drops and counts.
  void enable_queue(size_t capacity) {
    std::lock_guard<PiMutex> lock(mutex_);
    queue_.assign(capacity, T{});
    arrival_.assign(capacity, 0);
    head_ = tail_ = 0;
  }
  template <typename Fn> size_t drain(Fn&& fn) {
    size_t n = 0;
    while (true) {
      {
        std::lock_guard<PiMutex> lock(mutex_);
        fresh_ = false;  // the queue consumes what the slot announced
        if (head_ == tail_) break;
        drained_ = queue_[tail_ % queue_.size()];
        drained_arrival_ = arrival_[tail_ % queue_.size()];
        ++tail_;
      }
      fn(static_cast<const T&>(drained_), drained_arrival_);  // outside the lock
      ++n;
    }
    return n;
  }
  uint64_t queue_dropped() const { return queue_dropped_.load(std::memory_order_relaxed); }

  void on_data_available(fdds::DataReader* reader) override {
    fdds::SampleInfo info;
    while (reader->take_next_sample(&incoming_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const int64_t now = monotonic_ns();
      const uint64_t seq = incoming_.hdr().seq();
      {
        std::lock_guard<PiMutex> lock(mutex_);
        if constexpr (CarriesStrength<T>::value) {
          // An exclusive topic: only the owner's samples count (docs/fault-tolerance.md#hot-standby).
          if (exclusive_ && !arbiter_.offer(writer_id(info.publication_handle), incoming_.ownership_strength(), now,
                                            [](int64_t from, int64_t to) { return process_stall_log().stalled_ns(from, to); })) {
            not_owner_.fetch_add(1, std::memory_order_relaxed);
            continue;
          }
        }
        slot_ = incoming_;
        has_sample_ = true;
        fresh_ = true;
        // Latency and gaps are the flight's: from when the node armed its checks (not its start-up).
        const int64_t checked_from = gap_check_from_ns_.load(std::memory_order_relaxed);
        if (now >= checked_from) latency_.add((now - incoming_.hdr().stamp_ns()) * 1e-3);
        if (prev_arrival_ns_ > 0 && prev_arrival_ns_ >= checked_from) {
          const int64_t gap = now - prev_arrival_ns_;
          gaps_.add(gap * 1e-3);
          if (deadline_ns_ > 0 && gap > deadline_ns_) {
            gap_missed_.fetch_add(1, std::memory_order_relaxed);
            // machine: the probe saw the machine stalled for at least the excess (stall_log.hpp)
            if (process_stall_log().machine_caused(prev_arrival_ns_, now, gap - deadline_ns_)) {
              gap_missed_machine_.fetch_add(1, std::memory_order_relaxed);
              excess_machine_ns_.fetch_add(gap - deadline_ns_, std::memory_order_relaxed);
            } else {
              excess_software_ns_.fetch_add(gap - deadline_ns_, std::memory_order_relaxed);
              if (n_software_gaps_ < software_gaps_.size()) software_gaps_[n_software_gaps_++] = {now, gap};
            }
          }
        }
        prev_arrival_ns_ = now;
        // Loss from seq gaps, per writer (the last writer seen: exclusive topics
        // have one owner; a change of owner restarts the count).
        // (A decimated reader skips seqs by design: not counted.)
        if (!decimated_ && info.publication_handle == last_writer_ && seq > last_seq_ + 1) lost_ += seq - last_seq_ - 1;
        last_writer_ = info.publication_handle;
        last_seq_ = seq;
        if (!queue_.empty()) {
          if (head_ - tail_ < queue_.size()) {
            queue_[head_ % queue_.size()] = incoming_;
            arrival_[head_ % queue_.size()] = now;
            ++head_;
          } else {
            queue_dropped_.fetch_add(1, std::memory_order_relaxed);
          }
        }
      }
      received_.fetch_add(1, std::memory_order_relaxed);
      last_arrival_ns_.store(now, std::memory_order_relaxed);
      cv_.notify_one();
    }
  }
  void on_requested_deadline_missed(fdds::DataReader*, const fdds::RequestedDeadlineMissedStatus& s) override {
    requested_missed_.store(s.total_count, std::memory_order_relaxed);
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    matched_.store(s.current_count, std::memory_order_relaxed);
  }

 private:
  friend class Runtime;
  fdds::Subscriber* subscriber_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  const char* topic_name_ = "";
  PiMutex mutex_;  // shared with housekeeping's statistics reads: priority-inheriting (pi_mutex.hpp)
  std::condition_variable_any cv_;
  T slot_{}, incoming_{};
  bool has_sample_ = false, fresh_ = false;
  LatencyHistogram latency_, gaps_;
  int64_t prev_arrival_ns_ = 0, deadline_ns_ = 0;
  bool dds_deadline_ = false, decimated_ = false;
  std::atomic<uint64_t> gap_missed_{0}, gap_missed_machine_{0};
  std::atomic<int64_t> gap_check_from_ns_{0};
  std::atomic<int64_t> excess_machine_ns_{0}, excess_software_ns_{0};
  std::array<GapEvent, 8> software_gaps_{};  // under mutex_
  size_t n_software_gaps_ = 0;
  fdds::InstanceHandle_t last_writer_;
  uint64_t last_seq_ = 0;
  std::atomic<uint64_t> lost_{0}, received_{0}, requested_missed_{0}, queue_dropped_{0};
  std::atomic<int> matched_{0};
  std::vector<T> queue_;
  std::vector<int64_t> arrival_;
  uint64_t head_ = 0, tail_ = 0;
  T drained_{};
  int64_t drained_arrival_ = 0;
  std::atomic<int64_t> last_arrival_ns_{0};
  bool exclusive_ = false;
  OwnerArbiter arbiter_;  // under mutex_
  std::atomic<uint64_t> not_owner_{0};
};

class Runtime {
 public:
  // Loads the XML file and creates the participant. Throws RuntimeError with
  // a clear message: missing/malformed file, unknown profile, bad domain id.
  explicit Runtime(const RuntimeConfig& config);
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  template <typename T>
  std::unique_ptr<Writer<T>> make_writer(const TopicSpec& spec, EndpointOptions options = {});
  template <typename T>
  std::unique_ptr<Reader<T>> make_reader(const TopicSpec& spec, ReaderOptions options = {});

  // Endpoints delete their entities when destroyed; they must not outlive the Runtime.
  template <typename E> void destroy(std::unique_ptr<E>& endpoint);

  fdds::DomainParticipant* participant() { return participant_; }
  fdds::Subscriber* subscriber() { return subscriber_; }
  fdds::Publisher* publisher() { return publisher_; }
  fdds::DataWriterQos writer_qos(const char* profile) const;
  fdds::DataReaderQos reader_qos(const char* profile) const;
  int domain_id() const { return domain_id_; }
  const std::string& qos_file() const { return qos_file_; }
  bool secure() const { return security_.enabled; }
  // A topic's DDS name on this participant: the table's name under the vehicle's namespace.
  std::string topic_name(const char* table_name) const { return topics::vehicle_topic(table_name, vehicle_); }
  const std::string& vehicle() const { return vehicle_; }

  // Why an endpoint could not be created: with DDS-Security, a topic the
  // identity's permissions do not grant (the usual cause) is named as such.
  std::string endpoint_error(const char* topic, bool publish, const char* profile) const;

 private:
  fdds::Topic* topic_for(const char* name, fdds::TypeSupport type);
  fdds::TopicDescription* decimated_topic(const char* name, fdds::Topic* topic, const ReaderOptions& options);

  std::string qos_file_;
  int domain_id_ = 0;
  std::string vehicle_;
  SecurityConfig security_;  // enabled only once checked
  SecurityGrant grant_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, fdds::Topic*> topics_;
  std::map<std::string, fdds::ContentFilteredTopic*> filtered_;
  std::mutex mutex_;
};

// T's type support, which must be the topic table's type for the topic.
template <typename T> fdds::TypeSupport type_support_for(const TopicSpec& spec) {
  fdds::TypeSupport type(new typename TypeSupportOf<T>::type());
  if (type.get_type_name() != spec.type_name)
    throw RuntimeError(std::string("'") + spec.name + "' carries " + spec.type_name + ", not " + type.get_type_name());
  return type;
}

template <typename T>
std::unique_ptr<Writer<T>> Runtime::make_writer(const TopicSpec& spec, EndpointOptions options) {
  auto w = std::make_unique<Writer<T>>();
  fdds::DataWriterQos qos = writer_qos(spec.writer_profile);
  if (options.ownership_strength >= 0) qos.ownership_strength().value = static_cast<uint32_t>(options.ownership_strength);
  fdds::Topic* topic = topic_for(topic_name(spec.name).c_str(), type_support_for<T>(spec));
  w->publisher_ = publisher_;
  w->writer_ = publisher_->create_datawriter(topic, qos, w.get(), fdds::StatusMask::all());
  if (!w->writer_) throw RuntimeError(endpoint_error(topic->get_name().c_str(), true, spec.writer_profile));
  w->topic_name_ = topic->get_name().c_str();  // the Topic outlives its endpoints
  check_dds_deadline(spec, qos.deadline().period, spec.writer_profile);
  w->dds_deadline_ = has_dds_deadline(qos.deadline().period);
  w->deadline_ns_ = spec.deadline_ns;
  w->strength_.store(qos.ownership_strength().value, std::memory_order_relaxed);
  w->exclusive_ = spec.exclusive;
  return w;
}

template <typename T>
std::unique_ptr<Reader<T>> Runtime::make_reader(const TopicSpec& spec, ReaderOptions options) {
  auto r = std::make_unique<Reader<T>>();
  const fdds::DataReaderQos qos = reader_qos(spec.reader_profile);
  fdds::Topic* topic = topic_for(topic_name(spec.name).c_str(), type_support_for<T>(spec));
  r->topic_name_ = topic->get_name().c_str();
  check_dds_deadline(spec, qos.deadline().period, spec.reader_profile);
  r->dds_deadline_ = has_dds_deadline(qos.deadline().period);
  r->deadline_ns_ = spec.deadline_ns * std::max(1, options.take_every);
  r->decimated_ = options.take_every > 1;
  if (r->decimated_ && (options.tick_us <= 0 || spec.exclusive))
    throw RuntimeError(std::string("'") + spec.name + "': a decimated reader needs the plant's tick and a shared topic");
  r->exclusive_ = spec.exclusive;
  r->arbiter_.set_handover_ns(spec.handover_ns);
  if (spec.exclusive && (!CarriesStrength<T>::value || spec.handover_ns <= 0))
    throw RuntimeError(std::string("'") + spec.name + "' is exclusive but its type carries no ownership_strength or it has no hand-over time");
  r->subscriber_ = subscriber_;
  fdds::TopicDescription* source = r->decimated_ ? decimated_topic(r->topic_name_, topic, options) : topic;
  r->reader_ = subscriber_->create_datareader(source, qos, r.get(), fdds::StatusMask::all());
  if (!r->reader_) throw RuntimeError(endpoint_error(r->topic_name_, false, spec.reader_profile));
  return r;
}

template <typename E>
void Runtime::destroy(std::unique_ptr<E>& endpoint) {
  endpoint.reset();  // the endpoint deletes its own entity
}

}  // namespace quad::dds
