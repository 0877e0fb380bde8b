// Raw-payload subscription for the recorder: a TopicDataType registered under
// the IDL type's name that keeps each sample's serialized CDR bytes as
// received (encapsulation header included): no decode / re-encode. Samples go
// into a fixed ring (allocated once) that the recorder's loop drains.
#pragma once
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/topic/TopicDataType.hpp>

#include "clock.hpp"
#include "pi_mutex.hpp"
#include "common/owner_arbiter.hpp"  // writer_key
#include "runtime.hpp"
#include "tick_filter.hpp"
#include "topics.hpp"  // max_serialized_size

namespace quad::dds {

struct RawSample {
  std::vector<uint8_t> bytes;  // capacity = the type's max serialized size
  uint32_t size = 0;
};

class RawType : public fdds::TopicDataType {
 public:
  RawType(const std::string& name, uint32_t max_size) {
    setName(name.c_str());
    m_typeSize = max_size;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    auto* s = static_cast<RawSample*>(data);
    if (s->size > payload->max_size) return false;
    std::memcpy(payload->data, s->bytes.data(), s->size);
    payload->length = s->size;
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto* s = static_cast<RawSample*>(data);
    if (payload->length > s->bytes.size()) return false;
    std::memcpy(s->bytes.data(), payload->data, payload->length);
    s->size = payload->length;
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<RawSample*>(data)->size; };
  }
  void* createData() override { auto* s = new RawSample; s->bytes.resize(m_typeSize); return s; }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
  // Not declared bounded: data-sharing is off for every topic anyway
  // (deploy/qos/quad_qos.xml: a writer killed inside a shared segment's lock
  // aborts its data-sharing readers in Fast DDS 2.9.1).
};

// Batched reception for a participant's raw readers (the recorder's): having
// handled a sample younger than batch / 4 (the socket's queue is then about
// empty) the receive thread sleeps `batch`, and the samples published
// meanwhile wait in its socket; it then reads them back to back, one wake-up
// for them all. The sample's age (receive time - its DDS source time) tells a
// backlog (old) from the live edge (young) without access to the socket; and after each sleep the thread stays
// awake for batch / 4 whatever the ages say, so that a writer's clock off ours
// can never make it sleep more than 80 % of the time (it drains ~60 samples a
// millisecond; 6 arrive). Fast DDS's UDP receive thread serves every reader of
// the participant: one instance serves them all. batch 0: off.
class ReceiveBatching {
 public:
  explicit ReceiveBatching(int64_t batch_ns) : batch_ns_(batch_ns) {}
  void after_sample(int64_t age_ns) {
    if (batch_ns_ <= 0) return;
    const int64_t now = monotonic_ns();
    if (age_ns >= batch_ns_ / 4 || now - awake_since_ns_.load(std::memory_order_relaxed) < batch_ns_ / 4) return;
    std::this_thread::sleep_for(std::chrono::nanoseconds(batch_ns_));
    awake_since_ns_.store(monotonic_ns(), std::memory_order_relaxed);
    sleeps_.fetch_add(1, std::memory_order_relaxed);
  }
  uint64_t sleeps() const { return sleeps_.load(std::memory_order_relaxed); }

 private:
  int64_t batch_ns_;
  std::atomic<int64_t> awake_since_ns_{0};
  std::atomic<uint64_t> sleeps_{0};
};

// Raw-payload publication (quad-replay): recorded CDR bytes written as they
// are, with the topic's writer QoS (deadline, ownership, reliability).
class RawWriter {
 public:
  RawWriter(Runtime& rt, const TopicSpec& spec, uint32_t ownership_strength)
      : publisher_(rt.publisher()), participant_(rt.participant()) {
    sample_.bytes.resize(std::max<uint32_t>(max_serialized_size(spec), 64));
    fdds::TypeSupport type(new RawType(spec.type_name, static_cast<uint32_t>(sample_.bytes.size())));
    type.register_type(participant_);
    const std::string name = rt.topic_name(spec.name);
    topic_ = participant_->create_topic(name, spec.type_name, fdds::TOPIC_QOS_DEFAULT);
    if (!topic_) throw RuntimeError("replay: cannot create topic '" + name + "'");
    fdds::DataWriterQos qos = rt.writer_qos(spec.writer_profile);
    if (spec.exclusive) qos.ownership_strength().value = ownership_strength;
    writer_ = publisher_->create_datawriter(topic_, qos);
    if (!writer_) throw RuntimeError(rt.endpoint_error(name.c_str(), true, spec.writer_profile));
  }
  ~RawWriter() {
    if (writer_) publisher_->delete_datawriter(writer_);
    if (topic_) participant_->delete_topic(topic_);
  }
  // False when the payload is larger than the type allows or DDS refuses it.
  bool write(const uint8_t* data, size_t size) {
    if (size > sample_.bytes.size()) return false;
    std::memcpy(sample_.bytes.data(), data, size);
    sample_.size = static_cast<uint32_t>(size);
    return writer_->write(&sample_);
  }
  // Reliable topics: until every reader has acknowledged (or timeout_s).
  void flush(double timeout_s) {
    writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(timeout_s));
  }
  size_t capacity() const { return sample_.bytes.size(); }  // the largest payload [bytes]
  int matched() const {
    fdds::PublicationMatchedStatus st;
    writer_->get_publication_matched_status(st);
    return st.current_count;
  }

 private:
  fdds::Publisher* publisher_;
  fdds::DomainParticipant* participant_;
  fdds::Topic* topic_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  RawSample sample_;
};

class RawReader : public fdds::DataReaderListener {
 public:
  struct Entry { RawSample sample; int64_t receive_ns = 0; int64_t source_ns = 0; uint64_t writer = 0; };

  // decimation.take_every > 1: one plant tick in N, filtered at the writer
  // (tick_filter.hpp), through a content-filtered topic of this reader's own.
  RawReader(Runtime& rt, const std::string& topic, const std::string& type_name, uint32_t max_size,
            const fdds::DataReaderQos& qos, size_t capacity, ReceiveBatching* batching = nullptr,
            const ReaderOptions& decimation = {})
      : subscriber_(rt.subscriber()), topic_name_(topic), ring_(capacity), batching_(batching) {
    fdds::DomainParticipant* participant = rt.participant();
    for (auto& e : ring_) e.sample.bytes.resize(max_size);
    incoming_.bytes.resize(max_size);
    scratch_.sample.bytes.resize(max_size);
    fdds::TypeSupport type(new RawType(type_name, max_size));
    type.register_type(participant);
    fdds::Topic* t = participant->create_topic(topic, type_name, fdds::TOPIC_QOS_DEFAULT);
    if (!t) throw RuntimeError("recorder: cannot create topic '" + topic + "'");
    topic_ = t;
    participant_ = participant;
    fdds::TopicDescription* source = t;
    if (decimation.take_every > 1) {
      const std::vector<std::string> parameters{std::to_string(decimation.take_every), std::to_string(decimation.tick_us),
                                                std::to_string(decimation.phase)};
      filtered_ = participant->create_contentfilteredtopic(topic + "|raw_every_" + parameters[0] + "_ticks", t,
                                                           kTickFilterExpression, parameters, kTickFilterClass);
      if (!filtered_) throw RuntimeError("cannot create the decimated topic of '" + topic + "'");
      source = filtered_;
    }
    reader_ = subscriber_->create_datareader(source, qos, this, fdds::StatusMask::data_available());
    if (!reader_) throw RuntimeError("recorder: " + rt.endpoint_error(topic.c_str(), false, "raw"));
  }
  int matched_writers() const {
    fdds::SubscriptionMatchedStatus st;
    reader_->get_subscription_matched_status(st);
    return st.current_count;
  }
  ~RawReader() override {
    if (reader_) { reader_->set_listener(nullptr); subscriber_->delete_datareader(reader_); }
    if (filtered_) participant_->delete_contentfilteredtopic(filtered_);
    if (topic_) participant_->delete_topic(topic_);
  }

  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    void* data = &incoming_;
    int64_t newest_age_ns = -1;
    while (r->take_next_sample(data, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      const int64_t receive_ns = wall_ns();
      std::lock_guard<PiMutex> lock(mutex_);
      if (head_ - tail_ >= ring_.size()) { ++dropped_; continue; }
      Entry& e = ring_[head_ % ring_.size()];
      std::memcpy(e.sample.bytes.data(), incoming_.bytes.data(), incoming_.size);
      e.sample.size = incoming_.size;
      e.receive_ns = receive_ns;
      e.source_ns = static_cast<int64_t>(info.source_timestamp.seconds()) * 1000000000LL + info.source_timestamp.nanosec();
      // The writer's whole GUID (16 bytes): its last 8 alone (participant
      // counter + entity id) are the same for the same writer of two processes
      // (the prefix's process id is in bytes 4-7), which mixed two controllers'
      // status sequences into one and counted their offsets as loss.
      e.writer = writer_key(info.publication_handle.value, 16);
      ++head_;
      newest_age_ns = e.receive_ns - e.source_ns;
    }
    if (batching_ && newest_age_ns >= 0) batching_->after_sample(newest_age_ns);  // outside our lock
  }
  // fn(const Entry&) for every queued sample, outside the lock.
  template <typename Fn> size_t drain(Fn&& fn) {
    size_t n = 0;
    while (true) {
      {
        std::lock_guard<PiMutex> lock(mutex_);
        if (head_ == tail_) break;
        std::swap(scratch_, ring_[tail_ % ring_.size()]);  // O(1): buffers trade places
        ++tail_;
      }
      fn(static_cast<const Entry&>(scratch_));
      ++n;
    }
    return n;
  }
  uint64_t dropped() const { std::lock_guard<PiMutex> lock(mutex_); return dropped_; }
  const std::string& topic_name() const { return topic_name_; }

 private:
  fdds::Subscriber* subscriber_;
  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Topic* topic_ = nullptr;
  fdds::ContentFilteredTopic* filtered_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
  std::string topic_name_;
  RawSample incoming_;
  // The listener may run in a publishing real-time thread (a writer of this
  // process: intra-process delivery) while the draining loop ranks below it.
  mutable PiMutex mutex_;
  std::vector<Entry> ring_;
  Entry scratch_;
  uint64_t head_ = 0, tail_ = 0, dropped_ = 0;
  ReceiveBatching* batching_ = nullptr;
};

}  // namespace quad::dds
