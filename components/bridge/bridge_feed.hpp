// quad-bridge's DDS side: every flight topic as raw CDR (as the recorder
// reads them) into the server's Store, the page's topics decoded for the live
// view, and the client's requests written as the typed quad/control/select
// quadctl sends. Called on the server's io thread only.
#pragma once
#include <memory>
#include <vector>

#include "bridge_server.hpp"
#include "dds/raw_reader.hpp"
#include "dds/runtime.hpp"
#include "dds/topics.hpp"

namespace quad::bridge {

class Feed {
 public:
  // raw: the participant of the raw readers; typed: the select writer's (the
  // raw types carry the IDL names the typed participant registers).
  // rate_cap_hz: the clients' cap per channel; the shared 1 kHz streams are
  // read at twice it, filtered at their writers (what a client would never
  // get is not sent).
  Feed(dds::Runtime& raw, dds::Runtime& typed, const Profile& profile, Store& store, double rate_cap_hz);
  ~Feed();
  // The flight's topics (CDR, omgidl) and the bridge's own bridge/live (JSON).
  const std::vector<Channel>& channels() const { return channels_; }
  size_t topic_count() const { return topics_.size(); }
  // A reader for each topic a client watches or the page needs; none for the rest.
  void update_readers();
  // Every sample received since the last call: the newest per channel kept.
  void drain();
  void publish(const SelectRequest& request);

 private:
  dds::Runtime& raw_;
  dds::Runtime& typed_;
  Store& store_;
  std::vector<const dds::TopicSpec*> topics_;
  std::vector<Channel> channels_;
  std::vector<bool> always_;  // the page's topics (LiveView): always read
  dds::ReceiveBatching batching_;
  dds::ReaderOptions stream_decimation_;  // the shared 1 kHz streams' (take_every 1: all of them)
  std::vector<std::unique_ptr<dds::RawReader>> readers_;
  std::vector<uint64_t> decoded_;  // per channel: the count of the sample the page last took
  std::unique_ptr<dds::Writer<::quad::ControlSelect>> select_writer_;
};

}  // namespace quad::bridge
