#include "bridge_protocol.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

namespace quad::bridge {

using nlohmann::json;

namespace {
std::atomic<uint32_t> g_next_request{1};

std::string trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return std::string(s);
}

// The IDL's bounds of quad::ControlSelect (idl/quad.idl): longer text cannot be serialized.
constexpr size_t kMaxTarget = 16, kMaxInstance = 32, kMaxLaw = 16, kMaxKey = 48, kMaxParameters = 16;

const char* kSmcGains[] = {"kappa", "gamma", "tau1", "tau2", "beta1", "beta2"};

double smc_value(const SmcGains& g, const std::string& k) {
  if (k == "kappa") return g.kappa;
  if (k == "gamma") return g.gamma;
  if (k == "tau1") return g.tau1;
  if (k == "tau2") return g.tau2;
  if (k == "beta1") return g.beta1;
  return g.beta2;
}
}  // namespace

void seed_request_ids(uint32_t first) { g_next_request.store(std::max<uint32_t>(first & 0x7fffffff, 1)); }
uint32_t next_request_id() { return g_next_request.fetch_add(1) & 0x7fffffff; }

std::string choose_subprotocol(std::string_view offered) {
  while (!offered.empty()) {
    const size_t comma = offered.find(',');
    const std::string one = trim(offered.substr(0, comma));
    for (const char* p : kSubprotocols)
      if (one == p) return one;
    if (comma == std::string_view::npos) break;
    offered.remove_prefix(comma + 1);
  }
  return "";
}

bool token_ok(std::string_view target, std::string_view authorization, const std::string& token) {
  if (token.empty()) return true;
  if (authorization == "Bearer " + token) return true;
  const size_t q = target.find('?');
  if (q == std::string_view::npos) return false;
  std::string_view query = target.substr(q + 1);
  while (!query.empty()) {
    const size_t amp = query.find('&');
    if (query.substr(0, amp) == "token=" + token) return true;
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return false;
}

std::string listen_refusal(const std::string& address, const std::string& token) {
  const bool loopback = address == "127.0.0.1" || address == "::1" || address == "localhost" ||
                        address.rfind("127.", 0) == 0;
  if (loopback || !token.empty()) return "";
  return "listening on " + address + " (not loopback) needs --token: anyone who reaches it could swap the laws";
}

bool parse_select(std::string_view text, SelectRequest* out, std::string* why) {
  const json m = json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object()) { *why = "quad/control/select: expected a JSON object"; return false; }
  SelectRequest r;
  auto text_field = [&](const char* key, size_t max, std::string* dst) {
    if (!m.contains(key)) return true;
    if (!m[key].is_string()) { *why = std::string("quad/control/select: '") + key + "' must be a string"; return false; }
    *dst = m[key].get<std::string>();
    if (dst->size() >= max) { *why = std::string("quad/control/select: '") + key + "' is too long"; return false; }
    return true;
  };
  if (!text_field("target", kMaxTarget, &r.target) || !text_field("instance", kMaxInstance, &r.instance) ||
      !text_field("law", kMaxLaw, &r.law) || !text_field("form", kMaxLaw, &r.form))
    return false;
  if (r.target != "attitude" && r.target != "position") {
    *why = "quad/control/select: target must be \"attitude\" or \"position\"";
    return false;
  }
  if (m.contains("parameters")) {
    const json& ps = m["parameters"];
    if (!ps.is_array() || ps.size() > kMaxParameters) { *why = "quad/control/select: 'parameters' must be an array of at most 16"; return false; }
    for (const json& p : ps) {
      if (!p.is_object() || !p.contains("key") || !p["key"].is_string() || !p.contains("value") || !p["value"].is_number()) {
        *why = "quad/control/select: each parameter is {\"key\": text, \"value\": number}";
        return false;
      }
      const std::string key = p["key"].get<std::string>();
      const double v = p["value"].get<double>();
      if (key.size() >= kMaxKey || !std::isfinite(v)) { *why = "quad/control/select: parameter '" + key + "' too long or not finite"; return false; }
      r.parameters.emplace_back(key, v);
    }
  }
  if (r.law.empty() && r.form.empty() && r.parameters.empty()) { *why = "quad/control/select: nothing to do (no law, form or parameters)"; return false; }
  *out = std::move(r);
  return true;
}

// ---- GainBook ---------------------------------------------------------------------
void GainBook::configure(const Profile& p) {
  values_.clear();
  for (const char* k : kSmcGains) {
    values_[std::string("gains.attitude.") + k] = smc_value(p.gains.attitude, k);
    values_[std::string("gains.position.") + k] = smc_value(p.gains.position, k);
  }
}

std::string GainBook::target_of(const std::string& name) const {
  if (!values_.count(name)) return "";
  return name.rfind("gains.attitude.", 0) == 0 ? "attitude" : "position";
}

void GainBook::on_select(const SelectRequest& r) {
  seen_.push_back(r);
  if (seen_.size() > 64) seen_.pop_front();
}

void GainBook::on_outcome(uint32_t request_id, bool ok) {
  for (auto it = seen_.begin(); it != seen_.end(); ++it) {
    if (it->request_id != request_id) continue;
    if (ok)
      for (const auto& [key, v] : it->parameters) {
        const std::string full = key.find('.') == std::string::npos ? "gains." + it->target + "." + key : key;
        if (values_.count(full)) values_[full] = v;
      }
    seen_.erase(it);  // one answer is enough (a standby pair answers twice, alike)
    return;
  }
}

// ---- Connection ----------------------------------------------------------------------
void encode_message_data(uint32_t subscription, uint64_t timestamp_ns, const uint8_t* payload, size_t size, std::string* out) {
  out->resize(1 + 4 + 8 + size);
  char* p = out->data();
  p[0] = 0x01;
  for (int i = 0; i < 4; ++i) p[1 + i] = static_cast<char>((subscription >> (8 * i)) & 0xff);
  for (int i = 0; i < 8; ++i) p[5 + i] = static_cast<char>((timestamp_ns >> (8 * i)) & 0xff);
  if (size) std::memcpy(p + 13, payload, size);
}

void Connection::send_json(const json& j) { text_.push_back(j.dump()); }

void Connection::status(int level, const std::string& message) {
  send_json({{"op", "status"}, {"level", level}, {"message", message}});
}

void Connection::start(const std::string& server_name, const std::string& session_id) {
  send_json({{"op", "serverInfo"},
             {"name", server_name},
             {"capabilities", {"clientPublish", "parameters"}},
             {"supportedEncodings", {"json"}},
             {"metadata", {{"client_publish_topic", kClientPublishTopic}}},
             {"sessionId", session_id}});
  json channels = json::array();
  for (const Channel& c : *channels_) {
    json ch = {{"id", c.id}, {"topic", c.topic}, {"encoding", c.encoding}, {"schemaName", c.schema_name}, {"schema", c.schema}};
    if (!c.schema_encoding.empty()) ch["schemaEncoding"] = c.schema_encoding;
    channels.push_back(std::move(ch));
  }
  send_json({{"op", "advertise"}, {"channels", channels}});
}

const Channel* Connection::channel(uint32_t id) const {
  for (const Channel& c : *channels_)
    if (c.id == id) return &c;
  return nullptr;
}

void Connection::on_text(std::string_view text, int64_t now_ns, Actions* actions) {
  if (text.size() > kMaxClientMessageBytes) {
    status(2, "message of " + std::to_string(text.size()) + " bytes ignored (at most " + std::to_string(kMaxClientMessageBytes) + ")");
    return;
  }
  const json m = json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object() || !m.contains("op") || !m["op"].is_string()) {
    status(2, "malformed message: expected a JSON object with a string 'op'");
    return;
  }
  try {
    handle(m, now_ns, actions);
  } catch (const json::exception& e) {  // a field of the wrong type
    status(2, m["op"].get<std::string>() + ": malformed (" + e.what() + ")");
  }
}

void Connection::handle(const json& m, int64_t now_ns, Actions* actions) {
  const std::string op = m["op"].get<std::string>();
  if (op == "subscribe") subscribe(m);
  else if (op == "unsubscribe") unsubscribe(m);
  else if (op == "advertise") client_advertise(m);
  else if (op == "unadvertise") client_unadvertise(m);
  else if (op == "getParameters") get_parameters(m);
  else if (op == "setParameters") set_parameters(m, now_ns, actions);
  else status(2, "unknown op '" + op + "'");
}

void Connection::subscribe(const json& m) {
  for (const json& s : m.at("subscriptions")) {
    const uint32_t id = s.at("id").get<uint32_t>(), ch = s.at("channelId").get<uint32_t>();
    const Channel* c = channel(ch);
    if (!c) { status(2, "subscribe: no channel " + std::to_string(ch)); continue; }
    const bool taken = std::any_of(subs_.begin(), subs_.end(), [&](const Subscription& x) { return x.id == id || x.channel == ch; });
    if (taken) { status(2, "subscribe: subscription id " + std::to_string(id) + " or channel " + c->topic + " already subscribed"); continue; }
    Subscription sub;
    sub.id = id;
    sub.channel = ch;
    sub.taken = UINT64_MAX;  // the first sample offered is taken, whatever the count
    subs_.push_back(std::move(sub));
  }
}

void Connection::unsubscribe(const json& m) {
  for (const json& j : m.at("subscriptionIds")) {
    const uint32_t id = j.get<uint32_t>();
    auto it = std::find_if(subs_.begin(), subs_.end(), [&](const Subscription& s) { return s.id == id; });
    if (it == subs_.end()) { status(1, "unsubscribe: no subscription " + std::to_string(id)); continue; }
    subs_.erase(it);
  }
  next_sub_ = 0;
}

void Connection::client_advertise(const json& m) {
  for (const json& c : m.at("channels")) {
    const uint32_t id = c.at("id").get<uint32_t>();
    const std::string topic = c.at("topic").get<std::string>(), encoding = c.at("encoding").get<std::string>();
    if (topic != kClientPublishTopic || encoding != "json") {
      status(2, "advertise: a client may publish only " + std::string(kClientPublishTopic) + " (encoding json), not " + topic + " (" + encoding + ")");
      continue;
    }
    client_channels_[id] = topic;
  }
}

void Connection::client_unadvertise(const json& m) {
  for (const json& j : m.at("channelIds")) client_channels_.erase(j.get<uint32_t>());
}

json Connection::parameter_values(const std::vector<std::string>& names) const {
  json ps = json::array();
  const auto& v = gains_->values();
  if (names.empty())
    for (const auto& [name, value] : v) ps.push_back({{"name", name}, {"value", value}, {"type", "float64"}});
  for (const std::string& n : names)
    if (v.count(n)) ps.push_back({{"name", n}, {"value", v.at(n)}, {"type", "float64"}});
  return ps;
}

void Connection::get_parameters(const json& m) {
  std::vector<std::string> names;
  for (const json& n : m.at("parameterNames")) names.push_back(n.get<std::string>());
  for (const std::string& n : names)
    if (!gains_->values().count(n)) status(1, "getParameters: no parameter '" + n + "'");
  json reply = {{"op", "parameterValues"}, {"parameters", parameter_values(names)}};
  if (m.contains("id")) reply["id"] = m["id"];
  send_json(reply);
}

void Connection::set_parameters(const json& m, int64_t now_ns, Actions* actions) {
  std::map<std::string, SelectRequest> by_target;
  Pending pending{{}, m.contains("id") ? m["id"].get<std::string>() : "", {}, now_ns + kParameterTimeoutNs, true};
  for (const json& p : m.at("parameters")) {
    const std::string name = p.at("name").get<std::string>();
    const std::string target = gains_->target_of(name);
    if (target.empty()) { status(2, "setParameters: no parameter '" + name + "' (gains.attitude.* and gains.position.*)"); continue; }
    if (!p.contains("value") || !p["value"].is_number() || !std::isfinite(p["value"].get<double>())) {
      status(2, "setParameters: '" + name + "' needs a finite number");
      continue;
    }
    SelectRequest& r = by_target[target];
    r.target = target;
    r.parameters.emplace_back(name, p["value"].get<double>());
    pending.names.push_back(name);
  }
  for (auto& [target, r] : by_target) {
    r.request_id = next_request_id();
    pending.request_ids.push_back(r.request_id);
    actions->publish.push_back(r);
  }
  if (!pending.request_ids.empty()) pending_.push_back(std::move(pending));
}

void Connection::on_binary(const uint8_t* data, size_t size, int64_t now_ns, Actions* actions) {
  if (size > kMaxClientMessageBytes) { status(2, "binary message of " + std::to_string(size) + " bytes ignored"); return; }
  if (size < 5 || data[0] != 0x01) { status(2, "binary message: expected client message data (opcode 0x01, channel id, payload)"); return; }
  uint32_t ch = 0;
  for (int i = 0; i < 4; ++i) ch |= static_cast<uint32_t>(data[1 + i]) << (8 * i);
  if (!client_channels_.count(ch)) { status(2, "client message data on channel " + std::to_string(ch) + ", which it did not advertise"); return; }
  SelectRequest r;
  std::string why;
  if (!parse_select(std::string_view(reinterpret_cast<const char*>(data + 5), size - 5), &r, &why)) { status(2, why); return; }
  r.request_id = next_request_id();
  pending_.push_back({{r.request_id}, "", {}, now_ns + kParameterTimeoutNs, false});
  actions->publish.push_back(std::move(r));
}

void Connection::on_outcome(uint32_t request_id, const std::string& controller, bool ok, const std::string& reason) {
  for (auto it = pending_.begin(); it != pending_.end(); ++it) {
    auto id = std::find(it->request_ids.begin(), it->request_ids.end(), request_id);
    if (id == it->request_ids.end()) continue;
    it->request_ids.erase(id);
    if (!ok) status(2, controller + " rejected request " + std::to_string(request_id) + ": " + reason);
    else if (!it->parameters) status(0, controller + " accepted request " + std::to_string(request_id) + ": " + reason);
    if (it->request_ids.empty()) {
      if (it->parameters && !it->reply_id.empty())
        send_json({{"op", "parameterValues"}, {"parameters", parameter_values(it->names)}, {"id", it->reply_id}});
      pending_.erase(it);
    }
    return;
  }
}

void Connection::expire(int64_t now_ns) {
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (now_ns < it->deadline_ns) { ++it; continue; }
    status(2, "no controller answered request " + std::to_string(it->request_ids.front()) + " within 3 s");
    it = pending_.erase(it);
  }
}

void Connection::offer(uint32_t channel, const ChannelSample& sample, int64_t now_ns) {
  for (Subscription& s : subs_) {
    if (s.channel != channel || sample.count == s.taken || now_ns < s.next_due_ns) continue;
    if (s.taken != UINT64_MAX) s.dropped += sample.count - s.taken - 1;  // arrived between two takes
    if (s.pending) ++s.dropped;                                         // still unwritten: overwritten
    encode_message_data(s.id, static_cast<uint64_t>(sample.receive_ns), sample.bytes.data(), sample.size, &s.frame);
    s.pending = true;
    s.taken = sample.count;
    // The cap's next slot, on the period's grid unless the sample came late.
    s.next_due_ns = now_ns - s.next_due_ns < period_ns_ ? s.next_due_ns + period_ns_ : now_ns + period_ns_;
  }
}

bool Connection::next_frame(std::string* out, bool* binary) {
  if (!text_.empty()) {
    *out = std::move(text_.front());
    text_.pop_front();
    *binary = false;
    return true;
  }
  for (size_t k = 0; k < subs_.size(); ++k) {
    Subscription& s = subs_[(next_sub_ + k) % subs_.size()];
    if (!s.pending) continue;
    out->swap(s.frame);  // the buffers trade places: no copy, no allocation once both have grown
    s.pending = false;
    ++s.sent;
    ++sent_;
    next_sub_ = (next_sub_ + k + 1) % subs_.size();
    *binary = true;
    return true;
  }
  return false;
}

uint64_t Connection::dropped() const {
  uint64_t d = 0;
  for (const Subscription& s : subs_) d += s.dropped;
  return d;
}

}  // namespace quad::bridge
