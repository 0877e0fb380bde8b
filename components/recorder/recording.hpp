// What quad-recorder records and counts, without DDS: the topics (a subset
// of the topic table by --topics), each topic's received and lost samples
// (sequence gaps, per writer), and the recording.mcap they go into.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "../common/params.hpp"
#include "../common/topic_table.hpp"
#include "../mcap/mcap_writer.hpp"

namespace quad::recorder {

// The samples a topic's receive ring holds between the recorder's drains
// (every 5 ms): 8192, or 256 KiB of the largest sample, whichever is fewer.
// That is half a second or more of each topic at its rate (1 kHz true_state:
// 0.72 s; quad/health, 4.7 kB at about 80 a second: 0.7 s), many times the
// host's longest stalls, in a thirtieth of the memory of 8192 each (health
// alone took 38 MB): a vehicle process with its recorder stays under 60 MB.
inline size_t ring_capacity(uint32_t max_sample_bytes) {
  constexpr size_t kRingBytes = 1u << 18, kMaxSamples = 8192;
  return std::max<size_t>(16, std::min<size_t>(kMaxSamples, kRingBytes / std::max<uint32_t>(1, max_sample_bytes)));
}

// The topics of the table a flight has: the motion capture and the
// estimator's status only with estimator.kind ekf.
std::vector<const TopicSpec*> flight_topics(bool with_estimator);

// --topics A,B: those of flight_topics(true), in the table's order; empty:
// all. Throws std::invalid_argument naming an unknown topic.
std::vector<const TopicSpec*> choose_topics(const std::string& topic_list);

// Per topic: samples received and lost (seq gaps, per writer), and those a
// writer sent before the recorder matched it (its first seq - 1).
struct TopicCount {
  uint64_t received = 0, lost = 0, missed_at_start = 0, dropped_by_recorder = 0;
  std::map<uint64_t, uint64_t> last_seq;  // writer -> seq

  // One sample of `writer` with sequence number `seq`.
  void count(uint64_t writer, uint64_t seq) {
    ++received;
    auto [it, first] = last_seq.emplace(writer, seq);
    if (first) {
      missed_at_start += seq > 1 ? seq - 1 : 0;
    } else {
      if (seq > it->second + 1) lost += seq - it->second - 1;
      it->second = seq;
    }
  }
};

// DIR/recording.mcap opened for writing with the run's metadata (its
// profile) first, a channel per chosen topic (its omgidl schema once per
// type); `channels` per topic of `topics`: its channel, -1 when not
// recorded. False with the reason when it cannot be.
bool open_recording(mcap::McapWriter* writer, const std::string& out_dir, const Profile& p, const std::vector<const TopicSpec*>& topics,
                    const std::vector<const TopicSpec*>& chosen, std::vector<int>* channels, std::string* error);
// The recorded topics' counts as metadata and the recording's close; false on a write error.
bool close_recording(mcap::McapWriter* writer, const Profile& p, const std::vector<const TopicSpec*>& topics,
                     const std::vector<TopicCount>& counts, const std::vector<int>& channels);

}  // namespace quad::recorder
