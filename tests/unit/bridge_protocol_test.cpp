// The Foxglove WebSocket protocol core (components/bridge/bridge_protocol.hpp):
// messages, subscriptions with their rate cap, parameters, client publishing,
// bad input. Against an explicit clock: exact assertions.
#include <catch2/catch.hpp>

#include "bridge/bridge_protocol.hpp"

using namespace quad;
using namespace quad::bridge;
using nlohmann::json;

namespace {
std::vector<Channel> two_channels() {
  return {{1, "quad/plant/true_state", "cdr", "quad::TrueState", "module quad {};", "omgidl"},
          {2, "bridge/live", "json", "quad.bridge.Live", "{}", "jsonschema"}};
}

// Every queued reply, text ones parsed.
std::vector<json> texts(Connection& s) {
  std::vector<json> out;
  std::string f;
  bool binary = false;
  while (s.next_frame(&f, &binary))
    if (!binary) out.push_back(json::parse(f));
  return out;
}

ChannelSample sample(uint64_t count, uint8_t fill) {
  ChannelSample c;
  c.bytes.assign(8, fill);
  c.size = 8;
  c.receive_ns = 1000 + static_cast<int64_t>(count);
  c.count = count;
  return c;
}

struct Fixture {
  std::vector<Channel> channels = two_channels();
  GainBook gains;
  Connection connection{&channels, &gains, 50.0};
  Actions actions;
  Fixture() { gains.configure(Profile{}); connection.start("test", "1"); texts(connection); }
  std::vector<json> send(const json& j) { connection.on_text(j.dump(), 0, &actions); return texts(connection); }
};
}  // namespace

TEST_CASE("bridge: a client gets serverInfo then every channel with its schema", "[bridge]") {
  std::vector<Channel> channels = two_channels();
  GainBook gains;
  Connection s(&channels, &gains, 50.0);
  s.start("quad-bridge", "42");
  const auto m = texts(s);
  REQUIRE(m.size() == 2);
  CHECK(m[0]["op"] == "serverInfo");
  CHECK(m[0]["sessionId"] == "42");
  CHECK(m[0]["capabilities"] == json({"clientPublish", "parameters"}));
  CHECK(m[1]["op"] == "advertise");
  REQUIRE(m[1]["channels"].size() == 2);
  CHECK(m[1]["channels"][0]["encoding"] == "cdr");
  CHECK(m[1]["channels"][0]["schemaEncoding"] == "omgidl");
  CHECK(m[1]["channels"][0]["schemaName"] == "quad::TrueState");
  CHECK(m[1]["channels"][0]["schema"] == "module quad {};");
}

TEST_CASE("bridge: subprotocols, tokens and the listen address", "[bridge]") {
  CHECK(choose_subprotocol("foxglove.websocket.v1") == "foxglove.websocket.v1");
  CHECK(choose_subprotocol("other, foxglove.sdk.v1") == "foxglove.sdk.v1");
  CHECK(choose_subprotocol("chat") == "");
  CHECK(choose_subprotocol("") == "");
  CHECK(token_ok("/", "", ""));
  CHECK_FALSE(token_ok("/", "", "s3cret"));
  CHECK(token_ok("/?a=1&token=s3cret", "", "s3cret"));
  CHECK_FALSE(token_ok("/?token=s3cret2", "", "s3cret"));
  CHECK(token_ok("/", "Bearer s3cret", "s3cret"));
  CHECK(listen_refusal("127.0.0.1", "").empty());
  CHECK(listen_refusal("::1", "").empty());
  CHECK_FALSE(listen_refusal("0.0.0.0", "").empty());
  CHECK(listen_refusal("0.0.0.0", "t").empty());
}

TEST_CASE("bridge: the rate cap takes the newest sample and counts the rest as dropped", "[bridge]") {
  Fixture f;
  f.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 7}, {"channelId", 1}}}}});
  const int64_t ms = 1'000'000;
  // 1 kHz samples for 100 ms, offered at each 10 ms pass: a 50 Hz cap takes every other pass.
  std::vector<uint64_t> taken;
  for (int pass = 0; pass < 10; ++pass) {
    const uint64_t count = 10 * (pass + 1);
    f.connection.offer(1, sample(count, static_cast<uint8_t>(count)), pass * 10 * ms);
    std::string frame;
    bool binary = false;
    while (f.connection.next_frame(&frame, &binary)) {
      REQUIRE(binary);
      REQUIRE(frame.size() == 13 + 8);
      CHECK(static_cast<uint8_t>(frame[0]) == 0x01);
      CHECK(static_cast<uint8_t>(frame[1]) == 7);  // subscription id, little endian
      taken.push_back(static_cast<uint8_t>(frame[13]));
    }
  }
  CHECK(taken == std::vector<uint64_t>{10, 30, 50, 70, 90});
  const Subscription& s = f.connection.subscriptions().at(0);
  CHECK(s.sent == 5);
  CHECK(s.dropped == 4 * 19);  // between two takes; those before the first are not the subscription's
}

TEST_CASE("bridge: a client that reads nothing holds one sample per subscription", "[bridge]") {
  Fixture f;
  f.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", 1}}}}});
  for (int k = 1; k <= 1000; ++k) f.connection.offer(1, sample(k, 0), k * 20'000'000LL);
  const Subscription& s = f.connection.subscriptions().at(0);
  CHECK(s.pending);
  CHECK(s.sent == 0);
  CHECK(s.dropped == 999);  // every sample but the one waiting
  CHECK(s.frame.size() == 13 + 8);
  std::string frame;
  bool binary = false;
  REQUIRE(f.connection.next_frame(&frame, &binary));
  CHECK_FALSE(f.connection.next_frame(&frame, &binary));
}

TEST_CASE("bridge: bad input gets an error status and changes nothing", "[bridge]") {
  Fixture f;
  auto error_of = [&](const std::string& text) {
    f.connection.on_text(text, 0, &f.actions);
    const auto m = texts(f.connection);
    REQUIRE(m.size() >= 1);
    CHECK(m[0]["op"] == "status");
    CHECK(m[0]["level"] == 2);
    return m[0]["message"].get<std::string>();
  };
  CHECK_THAT(error_of("{not json"), Catch::Contains("malformed"));
  CHECK_THAT(error_of("[1,2]"), Catch::Contains("malformed"));
  CHECK_THAT(error_of(R"({"op": 3})"), Catch::Contains("malformed"));
  CHECK_THAT(error_of(R"({"op": "fly"})"), Catch::Contains("unknown op 'fly'"));
  CHECK_THAT(error_of(R"({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99}]})"), Catch::Contains("no channel 99"));
  CHECK_THAT(error_of(R"({"op": "subscribe", "subscriptions": [{"id": "x", "channelId": 1}]})"), Catch::Contains("subscribe: malformed"));
  CHECK_THAT(error_of(R"({"op": "subscribe"})"), Catch::Contains("subscribe: malformed"));
  CHECK_THAT(error_of(std::string(kMaxClientMessageBytes + 1, ' ')), Catch::Contains("ignored"));
  CHECK(f.connection.subscriptions().empty());
  // a second subscription to the same channel, or with an id in use
  f.send({{"op", "subscribe"}, {"subscriptions", {{{"id", 1}, {"channelId", 1}}}}});
  CHECK_THAT(error_of(R"({"op": "subscribe", "subscriptions": [{"id": 2, "channelId": 1}]})"), Catch::Contains("already"));
  CHECK(f.connection.subscriptions().size() == 1);
  // binary: too short, wrong opcode, a channel never advertised
  const uint8_t junk[] = {0x07, 1, 0, 0, 0, '{', '}'};
  f.connection.on_binary(junk, sizeof junk, 0, &f.actions);
  CHECK_THAT(texts(f.connection).at(0)["message"].get<std::string>(), Catch::Contains("opcode 0x01"));
  const uint8_t unknown[] = {0x01, 9, 0, 0, 0, '{', '}'};
  f.connection.on_binary(unknown, sizeof unknown, 0, &f.actions);
  CHECK_THAT(texts(f.connection).at(0)["message"].get<std::string>(), Catch::Contains("did not advertise"));
  CHECK(f.actions.publish.empty());
}

TEST_CASE("bridge: a client publishes a law swap on quad/control/select only", "[bridge]") {
  Fixture f;
  auto m = f.send({{"op", "advertise"}, {"channels", {{{"id", 3}, {"topic", "quad/plant/true_state"}, {"encoding", "json"}, {"schemaName", "x"}}}}});
  REQUIRE(m.size() == 1);
  CHECK_THAT(m[0]["message"].get<std::string>(), Catch::Contains("only quad/control/select"));
  CHECK(f.send({{"op", "advertise"}, {"channels", {{{"id", 4}, {"topic", kClientPublishTopic}, {"encoding", "json"}, {"schemaName", "quad::ControlSelect"}}}}}).empty());
  auto publish = [&](const std::string& body) {
    std::vector<uint8_t> frame = {0x01, 4, 0, 0, 0};
    frame.insert(frame.end(), body.begin(), body.end());
    f.connection.on_binary(frame.data(), frame.size(), 0, &f.actions);
    return texts(f.connection);
  };
  CHECK(publish(R"({"target": "attitude", "law": "ntsmc"})").empty());
  REQUIRE(f.actions.publish.size() == 1);
  CHECK(f.actions.publish[0].target == "attitude");
  CHECK(f.actions.publish[0].law == "ntsmc");
  const uint32_t id = f.actions.publish[0].request_id;
  f.connection.on_outcome(id, "attitude", true, "switching to ntsmc");
  m = texts(f.connection);
  REQUIRE(m.size() == 1);
  CHECK(m[0]["level"] == 0);
  CHECK_THAT(m[0]["message"].get<std::string>(), Catch::Contains("accepted"));
  // refused before anything is published
  CHECK_THAT(publish(R"({"target": "plant", "law": "x"})").at(0)["message"].get<std::string>(), Catch::Contains("target"));
  CHECK_THAT(publish(R"({"target": "attitude"})").at(0)["message"].get<std::string>(), Catch::Contains("nothing to do"));
  CHECK_THAT(publish(R"({"target": "attitude", "law": "a-law-name-far-too-long"})").at(0)["message"].get<std::string>(), Catch::Contains("too long"));
  CHECK_THAT(publish("nope").at(0)["message"].get<std::string>(), Catch::Contains("JSON object"));
  CHECK(f.actions.publish.size() == 1);
  // unanswered: an error after 3 s
  publish(R"({"target": "position", "law": "pid"})");
  f.connection.expire(kParameterTimeoutNs + 1);
  CHECK_THAT(texts(f.connection).at(0)["message"].get<std::string>(), Catch::Contains("no controller answered"));
}

TEST_CASE("bridge: gains are parameters, set through the controllers' answer", "[bridge]") {
  Fixture f;
  auto m = f.send({{"op", "getParameters"}, {"parameterNames", json::array()}, {"id", "all"}});
  REQUIRE(m.size() == 1);
  CHECK(m[0]["op"] == "parameterValues");
  CHECK(m[0]["id"] == "all");
  CHECK(m[0]["parameters"].size() == 12);
  m = f.send({{"op", "getParameters"}, {"parameterNames", {"gains.attitude.tau1"}}});
  CHECK(m.at(0)["parameters"][0]["value"] == Profile{}.gains.attitude.tau1);
  m = f.send({{"op", "setParameters"}, {"parameters", {{{"name", "gains.attitude.tau1"}, {"value", 321.0}}, {{"name", "gains.nope"}, {"value", 1}}}}, {"id", "s1"}});
  REQUIRE(m.size() == 1);  // the unknown one, at once
  CHECK_THAT(m[0]["message"].get<std::string>(), Catch::Contains("gains.nope"));
  REQUIRE(f.actions.publish.size() == 1);
  const SelectRequest r = f.actions.publish[0];
  CHECK(r.target == "attitude");
  REQUIRE(r.parameters.size() == 1);
  CHECK(r.parameters[0] == std::make_pair(std::string("gains.attitude.tau1"), 321.0));
  // The bridge sees its request on the bus and the controller's answer: the book follows.
  f.gains.on_select(r);
  f.gains.on_outcome(r.request_id, true);
  f.connection.on_outcome(r.request_id, "attitude", true, "kept stntsmc, gains updated");
  m = texts(f.connection);
  REQUIRE(m.size() == 1);
  CHECK(m[0]["op"] == "parameterValues");
  CHECK(m[0]["id"] == "s1");
  CHECK(m[0]["parameters"][0]["value"] == 321.0);
  // a rejected one: an error, the book unchanged
  f.send({{"op", "setParameters"}, {"parameters", {{{"name", "gains.attitude.gamma"}, {"value", 7.0}}}}, {"id", "s2"}});
  const SelectRequest bad = f.actions.publish.back();
  f.gains.on_select(bad);
  f.gains.on_outcome(bad.request_id, false);
  f.connection.on_outcome(bad.request_id, "attitude", false, "value 7 out of range");
  m = texts(f.connection);
  CHECK(m.at(0)["level"] == 2);
  CHECK(f.gains.values().at("gains.attitude.gamma") == Profile{}.gains.attitude.gamma);
  // a non-number
  m = f.send({{"op", "setParameters"}, {"parameters", {{{"name", "gains.attitude.tau1"}, {"value", "high"}}}}});
  CHECK_THAT(m.at(0)["message"].get<std::string>(), Catch::Contains("finite number"));
}
