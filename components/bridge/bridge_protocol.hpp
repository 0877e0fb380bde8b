// The Foxglove WebSocket protocol (ws-protocol v1, docs/live-view.md) as a
// pure core: one client's connection state (its subscriptions, each a rate cap
// with a newest-sample-wins slot; its client channels; its pending parameter
// requests) and the JSON and binary messages it exchanges. No socket, no DDS,
// no clock: quad-bridge feeds it text, bytes and `now_ns`, and sends what it
// returns.
#pragma once
#include <cstdint>
#include <deque>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/params.hpp"

namespace quad::bridge {

// Subprotocols a client may ask for (the Foxglove app offers one or the other).
inline constexpr const char* kSubprotocols[] = {"foxglove.websocket.v1", "foxglove.sdk.v1"};
// The one topic a client may publish (a law swap or gains, as quadctl sends them).
inline constexpr const char* kClientPublishTopic = "quad/control/select";

inline constexpr size_t kMaxClientMessageBytes = 64 * 1024;  // larger text or binary: an error status, ignored
inline constexpr size_t kMaxTextBacklog = 256;               // replies not yet sent; beyond: the client is dropped
inline constexpr int64_t kParameterTimeoutNs = 3'000'000'000;

// The first of the client's Sec-WebSocket-Protocol list we speak; "" when none.
std::string choose_subprotocol(std::string_view offered);
// Whether `target` (the request line's path and query) or an "Authorization:
// Bearer" header carries `token`; true when no token is required.
bool token_ok(std::string_view target, std::string_view authorization, const std::string& token);
// Refuses to serve a non-loopback address without a token: the reason, "" when allowed.
std::string listen_refusal(const std::string& address, const std::string& token);

struct Channel {
  uint32_t id = 0;
  std::string topic, encoding, schema_name, schema, schema_encoding;
};

// The newest sample of a channel (quad-bridge's store): `count` samples so far.
struct ChannelSample {
  std::vector<uint8_t> bytes;
  uint32_t size = 0;
  int64_t receive_ns = 0;  // wall clock at the bridge (messageData's timestamp)
  uint64_t count = 0;
};

// A law swap or gains for one controller (the typed quad/control/select quad-bridge publishes).
struct SelectRequest {
  uint32_t request_id = 0;
  std::string target, instance, law, form;
  std::vector<std::pair<std::string, double>> parameters;  // full keys ("gains.attitude.tau1")
};
// A client's quad/control/select message (JSON): its request, or the reason it is refused.
bool parse_select(std::string_view json_text, SelectRequest* out, std::string* why);

// The controllers' gains as Foxglove parameters ("gains.attitude.tau1", ...):
// the profile's values, then every change a controller accepted (from
// whoever: quadctl set too), seen on quad/control/select and confirmed on
// quad/control/status.
class GainBook {
 public:
  void configure(const Profile& profile);
  const std::map<std::string, double>& values() const { return values_; }
  // The controller ("attitude" | "position") a parameter belongs to; "" when unknown.
  std::string target_of(const std::string& name) const;
  void on_select(const SelectRequest& request);  // a request seen on the bus
  void on_outcome(uint32_t request_id, bool ok);  // a controller's answer
 private:
  std::map<std::string, double> values_;
  std::deque<SelectRequest> seen_;  // the last requests (bounded)
};

struct Subscription {
  uint32_t id = 0, channel = 0;
  int64_t next_due_ns = 0;
  uint64_t taken = 0;      // the channel's count at the last sample taken
  uint64_t sent = 0, dropped = 0;
  bool pending = false;    // `frame` holds a sample not yet written
  std::string frame;       // messageData, reused (capacity = the largest sample)
};

// What a message from the client asks the bridge to do, besides the replies.
struct Actions {
  std::vector<SelectRequest> publish;  // to quad/control/select (request ids given by the bridge)
};

class Connection {
 public:
  Connection(const std::vector<Channel>* channels, const GainBook* gains, double rate_cap_hz)
      : channels_(channels), gains_(gains), period_ns_(static_cast<int64_t>(1e9 / rate_cap_hz)) {}

  // serverInfo and advertise: the first two messages a client gets.
  void start(const std::string& server_name, const std::string& session_id);
  // A text or binary message from the client. Errors become a status reply.
  void on_text(std::string_view text, int64_t now_ns, Actions* actions);
  void on_binary(const uint8_t* data, size_t size, int64_t now_ns, Actions* actions);
  // A controller answered request `request_id` (its parameter request or a published select).
  void on_outcome(uint32_t request_id, const std::string& controller, bool ok, const std::string& reason);
  // Requests that got no answer in time: an error status each.
  void expire(int64_t now_ns);

  // Takes channel `channel`'s newest sample into each of its subscriptions that
  // is due at `now_ns` (the rate cap); an untaken or overwritten sample counts as dropped.
  void offer(uint32_t channel, const ChannelSample& sample, int64_t now_ns);
  // The next message to write: text first, then the pending samples in turn.
  // False when nothing waits. `binary` tells the frame's kind.
  bool next_frame(std::string* out, bool* binary);

  bool overflowed() const { return text_.size() > kMaxTextBacklog; }
  const std::vector<Subscription>& subscriptions() const { return subs_; }
  uint64_t sent() const { return sent_; }
  uint64_t dropped() const;
  void status(int level, const std::string& message);  // 0 info, 1 warning, 2 error

 private:
  struct Pending { std::vector<uint32_t> request_ids; std::string reply_id; std::vector<std::string> names; int64_t deadline_ns; bool parameters; };
  void handle(const nlohmann::json& m, int64_t now_ns, Actions* actions);
  void subscribe(const nlohmann::json& m);
  void unsubscribe(const nlohmann::json& m);
  void client_advertise(const nlohmann::json& m);
  void client_unadvertise(const nlohmann::json& m);
  void get_parameters(const nlohmann::json& m);
  void set_parameters(const nlohmann::json& m, int64_t now_ns, Actions* actions);
  void send_json(const nlohmann::json& j);
  nlohmann::json parameter_values(const std::vector<std::string>& names) const;
  const Channel* channel(uint32_t id) const;

  const std::vector<Channel>* channels_;
  const GainBook* gains_;
  int64_t period_ns_;
  std::deque<std::string> text_;
  std::vector<Subscription> subs_;
  std::map<uint32_t, std::string> client_channels_;  // id -> topic
  std::vector<Pending> pending_;
  size_t next_sub_ = 0;
  uint64_t sent_ = 0;
};

// Request ids for the bridge's publications, unique across connections; seeded
// once (quad-bridge: from the clock, so that two bridges' ids differ).
void seed_request_ids(uint32_t first);
uint32_t next_request_id();

// Binary messageData: opcode 0x01, subscription id, timestamp [ns], payload (little endian).
void encode_message_data(uint32_t subscription, uint64_t timestamp_ns, const uint8_t* payload, size_t size, std::string* out);

}  // namespace quad::bridge
