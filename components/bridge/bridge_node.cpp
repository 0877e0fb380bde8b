// quad-bridge: a flight, live, for the Foxglove app and a built-in page
// (docs/live-view.md). It subscribes to every topic as raw CDR (as the
// recorder does) and serves the Foxglove WebSocket protocol (bridge_protocol.hpp)
// and the page over HTTP on one port; the controllers' gains are parameters,
// and a client's quad/control/select becomes the typed request quadctl sends.
// It never holds the vehicle back: every thread at SCHED_OTHER, per channel
// and client a rate cap with newest-sample-wins (bounded memory whatever a
// client does), nothing it waits for upstream.
#include <signal.h>
#include <sys/resource.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <cstdio>
#include <list>
#include <memory>
#include <future>
#include <optional>
#include <thread>

#include "bridge_page.hpp"
#include "bridge_protocol.hpp"
#include "cdr/cdr.hpp"
#include "common/cli.hpp"
#include "common/config.hpp"
#include "common/histogram.hpp"
#include "dds/raw_reader.hpp"
#include "dds/runtime.hpp"
#include "idl_text.hpp"
#include "live_view.hpp"
#include "recorder/recording.hpp"

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using namespace quad;
using namespace quad::dds;

namespace {

const char* kUsage =
    "usage: quad-bridge [--listen ADDR] [--port N] [--token T] [--rate-cap HZ] [--max-clients N]\n"
    "                   [--profile FILE] [--set key=value]... [--domain N] [--qos FILE] [--duration S]\n"
    "                   [--secure [--security-dir DIR] [--identity NAME]]\n"
    "Serves a running flight live on one port: the Foxglove WebSocket protocol (ws://ADDR:PORT,\n"
    "subprotocol foxglove.websocket.v1 or foxglove.sdk.v1: every topic as CDR with its omgidl schema,\n"
    "the controllers' gains as parameters, client publishing on quad/control/select) and the\n"
    "built-in page at http://ADDR:PORT/ (plots, health, a law swap and gain control).\n"
    "  --listen ADDR     address to listen on (default 127.0.0.1); any other needs --token\n"
    "  --port N          TCP port (default 8765; 0: any free one, printed)\n"
    "  --token T         every request and upgrade must carry ?token=T or 'Authorization: Bearer T' (else 401)\n"
    "  --rate-cap HZ     per channel and client: at most HZ samples a second, newest wins (default 50)\n"
    "  --max-clients N   WebSocket clients at once (default 8; more get 503)\n"
    "  --profile FILE    the stack's profile (its gains, estimator, QoS); --set overrides a key\n"
    "  --domain N        DDS domain id (default: the profile's, or $QUAD_DOMAIN_ID)\n"
    "  --vehicle NAME    a fleet's vehicle: its topics under quad/NAME/ (vehicle.name; docs/fleet.md)\n"
    "  --duration S      stop by itself after S seconds\n"
    "  --secure          DDS-Security as identity 'bridge' (reads every topic, writes only quad/control/select)\n"
    "exit codes: 0 ok, 1 runtime failure, 2 bad arguments (a non-loopback --listen without --token)\n";


struct Options {
  std::string listen = "127.0.0.1", token, qos, profile_file;
  std::vector<std::string> overrides;
  int port = 8765, domain = -1, max_clients = 8;
  double rate_cap_hz = 50.0, duration_s = 0.0;
  SecurityConfig security;
};

Options parse(int argc, char** argv) {
  cli::standard_flags(argc, argv, "quad-bridge", kUsage);
  auto usage_error = [](const std::string& m) { cli::usage_error("quad-bridge", m, kUsage); };
  Options o;
  o.security.identity = "bridge";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { if (i + 1 >= argc) usage_error(a + " needs a value"); return argv[++i]; };
    auto number = [&](double lo, double hi) {
      const std::string v = next();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !(x >= lo && x <= hi)) usage_error(a + " expects a number in [" + fmt::format("{}, {}", lo, hi) + "], got '" + v + "'");
      return x;
    };
    if (a == "--listen") o.listen = next();
    else if (a == "--port") o.port = static_cast<int>(number(0, 65535));
    else if (a == "--token") { o.token = next(); if (o.token.empty()) usage_error("--token must not be empty"); }
    else if (a == "--rate-cap") o.rate_cap_hz = number(0.1, 1000);
    else if (a == "--max-clients") o.max_clients = static_cast<int>(number(1, 64));
    else if (a == "--profile") o.profile_file = next();
    else if (a == "--set") o.overrides.push_back(next());
    else if (a == "--vehicle") o.overrides.push_back("vehicle.name=" + next());
    else if (a == "--domain") o.domain = static_cast<int>(number(0, 232));
    else if (a == "--qos") o.qos = next();
    else if (a == "--duration") o.duration_s = number(0, 1e7);
    else if (a == "--secure") o.security.enabled = true;
    else if (a == "--security-dir") { o.security.enabled = true; o.security.dir = next(); }
    else if (a == "--identity") { o.security.enabled = true; o.security.identity = next(); }
    else usage_error("unknown option '" + a + "'");
  }
  if (o.listen == "localhost") o.listen = "127.0.0.1";
  boost::system::error_code bad_address;
  net::ip::make_address(o.listen, bad_address);
  if (bad_address) usage_error("--listen expects an IP address, got '" + o.listen + "'");
  const std::string refusal = bridge::listen_refusal(o.listen, o.token);
  if (!refusal.empty()) usage_error(refusal);
  return o;
}

double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// What the DDS side hands the clients: the io thread's alone (its tick drains
// the readers into it, then passes it on), so it needs no lock.
struct Store {
  std::vector<bridge::ChannelSample> samples;  // per channel index: the newest
  bridge::LiveView live;
  std::vector<bridge::SelectRequest> selects;  // seen on quad/control/select since the last pass
  struct Outcome { uint32_t id; std::string controller, reason; bool ok; };
  std::vector<Outcome> outcomes;               // answers seen on quad/control/status
  uint64_t undecodable = 0;
  // Per channel: the clients subscribed (set by the io thread). A topic
  // nobody watches and the page does not need has no reader: receiving a
  // 1 kHz stream is the bridge's largest cost.
  std::vector<int> watchers;
};

class Server;

// One WebSocket client: its protocol connection, one write in flight at a time.
class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(tcp::socket socket, Server& server, bridge::Connection connection)
      : ws_(std::move(socket)), server_(server), connection_(std::move(connection)) {}
  void start(http::request<http::string_body> request, const std::string& subprotocol);
  void flush();
  void close(const std::string& why = "");
  bridge::Connection& connection() { return connection_; }
  bool open() const { return open_; }

 private:
  void read();
  websocket::stream<beast::tcp_stream> ws_;
  Server& server_;
  bridge::Connection connection_;
  beast::flat_buffer in_;
  std::string out_;
  bool writing_ = false, open_ = false;
};

class Server {
 public:
  Server(net::io_context& io, const Options& o, std::vector<bridge::Channel> channels, Store& store,
         const Profile& profile, std::function<void(const bridge::SelectRequest&)> publish)
      : io_(io), acceptor_(io), options_(o), channels_(std::move(channels)), store_(store), publish_(std::move(publish)),
        session_id_(std::to_string(wall_ns())) {
    gains_.configure(profile);
    const tcp::endpoint at(net::ip::make_address(o.listen), static_cast<unsigned short>(o.port));
    acceptor_.open(at.protocol());
    acceptor_.set_option(net::socket_base::reuse_address(true));
    acceptor_.bind(at);  // throws: address in use, not ours
    acceptor_.listen();
    live_index_ = channels_.size() - 1;
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  void start() { accept(); }
  const std::vector<bridge::Channel>& channels() const { return channels_; }
  const bridge::GainBook& gains() const { return gains_; }
  const Options& options() const { return options_; }
  int clients() const { return static_cast<int>(clients_.size()); }
  uint64_t sent() const { return sent_gone_ + sum([](bridge::Connection& s) { return s.sent(); }); }
  uint64_t dropped() const { return dropped_gone_ + sum([](bridge::Connection& s) { return s.dropped(); }); }
  bool admit() const { return clients() < options_.max_clients; }
  void add(std::shared_ptr<Client> c) { clients_.push_back(std::move(c)); }
  void remove(Client* c) {
    for (auto it = clients_.begin(); it != clients_.end(); ++it)
      if (it->get() == c) { sent_gone_ += c->connection().sent(); dropped_gone_ += c->connection().dropped(); clients_.erase(it); break; }
    count_watchers();
  }
  // The subscriptions per channel, for the DDS side's readers.
  void count_watchers() {
    std::vector<int> n(store_.samples.size(), 0);
    for (const auto& c : clients_)
      for (const auto& sub : c->connection().subscriptions())
        if (sub.channel >= 1 && sub.channel <= n.size()) ++n[sub.channel - 1];
    store_.watchers = n;
  }
  void act(const bridge::Actions& a) {
    for (const auto& r : a.publish) publish_(r);  // a DDS write, outside every lock of ours
  }
  bridge::Connection new_connection() { return bridge::Connection(&channels_, &gains_, options_.rate_cap_hz); }
  const std::string& session_id() const { return session_id_; }
  void set_cpu_percent(double p) { cpu_percent_ = p; }
  double cpu_percent() const { return cpu_percent_; }
  std::string stats_json() const {
    uint64_t received = 0;  // samples of every topic read so far
    for (const auto& c : store_.samples) received += c.count;
    nlohmann::json j = {{"clients", clients()}, {"received", received}, {"sent", sent()}, {"dropped", dropped()}, {"cpu_percent", cpu_percent_},
                        {"rate_cap_hz", options_.rate_cap_hz}, {"tick_lateness_p99_us", lateness_.stats().p99_us},
                        {"age_at_write_p50_us", age_.stats().p50_us}, {"age_at_write_p99_us", age_.stats().p99_us}};
    return j.dump();
  }
  HistogramStats lateness() const { return lateness_.stats(); }
  // A CDR sample's age as its write starts: publish stamp (its header) to now.
  void note_write(const std::string& frame) {
    cdr::RawHeader h;
    const auto* payload = reinterpret_cast<const uint8_t*>(frame.data()) + 13;
    if (frame.size() > 13 && cdr::parse_header(payload, frame.size() - 13, &h)) age_.add((monotonic_ns() - h.stamp_ns) * 1e-3);
  }
  HistogramStats age() const { return age_.stats(); }

 private:
  template <typename F> uint64_t sum(F f) const {
    uint64_t n = 0;
    for (const auto& c : clients_) n += f(c->connection());
    return n;
  }
  void accept();
  // The one 100 Hz tick, on absolute times: the DDS side's work (its readers,
  // their drain into the store), then the newest samples to the due
  // subscriptions, the live channel at 20 Hz, answers to their requests. One
  // thread for both: on this VM a wake-up costs more than the work.
 public:
  void start_ticks(std::function<void(int64_t)> dds_side) {
    dds_side_ = std::move(dds_side);
    schedule(monotonic_ns());
  }
  uint64_t ticks() const { return ticks_; }
  uint64_t skipped() const { return skipped_; }

 private:
  void schedule(int64_t at_ns) {
    next_tick_ns_ = at_ns;
    tick_.expires_after(std::chrono::nanoseconds(std::max<int64_t>(0, at_ns - monotonic_ns())));
    tick_.async_wait([this](beast::error_code ec) {
      if (ec) return;
      const int64_t now = monotonic_ns();
      lateness_.add((now - next_tick_ns_) * 1e-3);
      ++ticks_;
      dds_side_(now);
      pass(now);
      int64_t next = next_tick_ns_ + kTickNs;
      const int64_t after = monotonic_ns();
      if (next <= after) {  // overran or stalled: on from now, not a burst
        skipped_ += static_cast<uint64_t>((after - next) / kTickNs) + 1;
        next = after + kTickNs;
      }
      schedule(next);
    });
  }
  static constexpr int64_t kTickNs = 10'000'000;  // a sample waits at most this for its pass

 private:
  void pass(int64_t now);

  net::io_context& io_;
  tcp::acceptor acceptor_;
  Options options_;
  std::vector<bridge::Channel> channels_;
  Store& store_;
  std::function<void(const bridge::SelectRequest&)> publish_;
  std::string session_id_;
  bridge::GainBook gains_;
  std::list<std::shared_ptr<Client>> clients_;
  uint64_t sent_gone_ = 0, dropped_gone_ = 0, passes_ = 0;
  size_t live_index_ = 0;
  double cpu_percent_ = 0.0;
  LatencyHistogram lateness_, age_;
  net::steady_timer tick_{io_};
  std::function<void(int64_t)> dds_side_;
  int64_t next_tick_ns_ = 0;
  uint64_t ticks_ = 0, skipped_ = 0;
  bridge::ChannelSample live_;
};

http::response<http::string_body> reply(const http::request<http::string_body>& req, http::status status,
                                        const std::string& type, std::string body) {
  http::response<http::string_body> res{status, req.version()};
  res.set(http::field::server, "quad-bridge");
  res.set(http::field::content_type, type);
  res.set(http::field::cache_control, "no-store");
  res.keep_alive(false);
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

// One HTTP connection: a request, then the page, the figures, a 401/404, or the WebSocket upgrade.
class HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(tcp::socket s, Server& server) : stream_(std::move(s)), server_(server) {}
  void run() {
    parser_.emplace();
    parser_->body_limit(bridge::kMaxClientMessageBytes);
    parser_->header_limit(16 * 1024);
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_request(ec); });
  }

 private:
  void on_request(beast::error_code ec) {
    if (ec) {
      if (ec != http::error::end_of_stream) respond(http::request<http::string_body>{}, http::status::bad_request, "text/plain", "bad request: " + ec.message() + "\n");
      return;
    }
    http::request<http::string_body> req = parser_->release();
    const std::string target(req.target());
    if (!bridge::token_ok(target, std::string(req[http::field::authorization]), server_.options().token))
      return respond(req, http::status::unauthorized, "text/plain", "401: this bridge needs ?token=... (quad-bridge --token)\n");
    if (websocket::is_upgrade(req)) {
      const std::string sp = bridge::choose_subprotocol(std::string(req[http::field::sec_websocket_protocol]));
      if (sp.empty()) return respond(req, http::status::bad_request, "text/plain", "WebSocket subprotocol must be foxglove.websocket.v1 or foxglove.sdk.v1\n");
      if (!server_.admit()) return respond(req, http::status::service_unavailable, "text/plain", "too many clients (--max-clients)\n");
      stream_.expires_never();
      auto client = std::make_shared<Client>(stream_.release_socket(), server_, server_.new_connection());
      client->start(std::move(req), sp);
      return;
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return respond(req, http::status::method_not_allowed, "text/plain", "only GET\n");
    const std::string path = target.substr(0, target.find('?'));
    if (path == "/" || path == "/index.html") return respond(req, http::status::ok, "text/html; charset=utf-8", bridge::kPageHtml);
    if (path == "/stats.json") return respond(req, http::status::ok, "application/json", server_.stats_json() + "\n");
    respond(req, http::status::not_found, "text/plain", "404: " + path + " (the page is at /)\n");
  }
  void respond(const http::request<http::string_body>& req, http::status status, const std::string& type, std::string body) {
    auto res = std::make_shared<http::response<http::string_body>>(reply(req, status, type, std::move(body)));
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }
  beast::tcp_stream stream_;
  Server& server_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

void Server::accept() {
  acceptor_.async_accept([this](beast::error_code ec, tcp::socket s) {
    if (ec == net::error::operation_aborted) return;
    if (!ec) std::make_shared<HttpConnection>(std::move(s), *this)->run();
    accept();
  });
}

void Server::pass(int64_t now) {
  ++passes_;
  for (const auto& r : store_.selects) gains_.on_select(r);
  store_.selects.clear();
  const std::vector<Store::Outcome> outcomes = std::move(store_.outcomes);
  store_.outcomes.clear();
  if (passes_ % 5 == 0 && store_.live.has_state()) {  // 20 Hz
    const std::string j = store_.live.json({clients(), sent(), dropped(), cpu_percent_});
    live_.bytes.assign(j.begin(), j.end());
    live_.size = static_cast<uint32_t>(j.size());
    live_.receive_ns = wall_ns();
    ++live_.count;
  }
  for (const auto& o : outcomes) gains_.on_outcome(o.id, o.ok);
  for (auto it = clients_.begin(); it != clients_.end();) {
    Client& c = **it;
    bridge::Connection& s = c.connection();
    for (const auto& o : outcomes) s.on_outcome(o.id, o.controller, o.ok, o.reason);
    s.expire(now);
    for (size_t i = 0; i < store_.samples.size(); ++i)
      if (store_.samples[i].count && store_.samples[i].size) s.offer(channels_[i].id, store_.samples[i], now);
    if (live_.count) s.offer(channels_[live_index_].id, live_, now);
    ++it;  // before flush: a failed write may remove the client
    if (s.overflowed()) { spdlog::warn("a client left {} replies unread: disconnected", bridge::kMaxTextBacklog); c.close(); continue; }
    c.flush();
  }
}

void Client::start(http::request<http::string_body> request, const std::string& subprotocol) {
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.set_option(websocket::stream_base::decorator([subprotocol](websocket::response_type& res) {
    res.set(http::field::server, "quad-bridge");
    res.set(http::field::sec_websocket_protocol, subprotocol);
  }));
  // Larger than the protocol's limit, so that an oversized message gets an
  // error status (Connection) instead of a closed connection; beyond 1 MiB: closed (1009).
  ws_.read_message_max(1 << 20);
  ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
    if (ec) return;
    self->open_ = true;
    self->server_.add(self);
    self->connection_.start("quad-bridge", self->server_.session_id());
    spdlog::info("client connected ({} now)", self->server_.clients());
    self->read();
    self->flush();
  });
}

void Client::read() {
  ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, size_t) {
    if (ec) {
      if (ec == websocket::error::message_too_big) spdlog::warn("a client sent a message over 1 MiB: disconnected");
      self->close(ec == websocket::error::closed ? "closed by the client" : "read: " + ec.message());
      return;
    }
    bridge::Actions actions;
    const auto data = self->in_.cdata();
    const auto* bytes = static_cast<const uint8_t*>(data.data());
    if (self->ws_.got_text())
      self->connection_.on_text(std::string_view(reinterpret_cast<const char*>(bytes), data.size()), monotonic_ns(), &actions);
    else
      self->connection_.on_binary(bytes, data.size(), monotonic_ns(), &actions);
    self->in_.consume(self->in_.size());
    self->server_.act(actions);
    self->server_.count_watchers();
    self->flush();
    self->read();
  });
}

void Client::flush() {
  if (writing_ || !open_) return;
  bool binary = false;
  if (!connection_.next_frame(&out_, &binary)) return;
  writing_ = true;
  if (binary) server_.note_write(out_);
  ws_.binary(binary);
  ws_.async_write(net::buffer(out_), [self = shared_from_this()](beast::error_code ec, size_t) {
    self->writing_ = false;
    if (ec) { self->close("write: " + ec.message()); return; }
    self->flush();
  });
}

void Client::close(const std::string& why) {
  if (!open_) return;
  open_ = false;
  server_.remove(this);
  spdlog::info("client gone{} ({} left)", why.empty() ? "" : ": " + why, server_.clients());
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().close(ignored);
}

// The typed quad/control/select a client's request becomes (as quadctl's).
::quad::ControlSelect to_message(const bridge::SelectRequest& r) {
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

bridge::SelectRequest from_message(const ::quad::ControlSelect& m) {
  bridge::SelectRequest r;
  r.request_id = m.request_id();
  r.target = m.target().to_string();
  for (const auto& p : m.parameters()) r.parameters.emplace_back(p.key().to_string(), p.value());
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  Profile profile;
  try {
    profile = load_profile(o.profile_file, o.overrides);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "quad-bridge: %s\n", e.what());
    return 2;
  }
  cli::stop_on_signals();
  signal(SIGPIPE, SIG_IGN);
  try {
    bridge::seed_request_ids(static_cast<uint32_t>(monotonic_ns() >> 10));
    RuntimeConfig rc;
    rc.qos_file = o.qos.empty() ? profile.runtime.qos_file : o.qos;
    rc.participant_profile = profile.runtime.participant_profile;
    rc.domain_id = o.domain >= 0 ? o.domain : domain_id_from_env(profile.runtime.domain_id);
    rc.security = o.security;
    rc.participant_name = "bridge_raw";
    rc.vehicle = profile.vehicle.name;
    // Raw readers on a participant of their own (the raw types carry the IDL
    // names the typed participant registers for its select writer).
    Runtime raw_rt(rc);
    rc.participant_name = "bridge";
    Runtime typed_rt(rc);
    const std::vector<const TopicSpec*> topics = recorder::flight_topics(profile.estimator.kind == "ekf");
    std::vector<bridge::Channel> channels;
    for (size_t i = 0; i < topics.size(); ++i)
      channels.push_back({static_cast<uint32_t>(i + 1), raw_rt.topic_name(topics[i]->name), "cdr", topics[i]->type_name, kIdlText, "omgidl"});
    channels.push_back({static_cast<uint32_t>(topics.size() + 1), "bridge/live", "json", "quad.bridge.Live", bridge::LiveView::schema(), "jsonschema"});
    Store store;
    store.samples.resize(topics.size());
    // The 1 kHz streams in batches (as the recorder's): one wake-up of the
    // receive thread for several samples. On this VM a wake-up costs more
    // than the sample; kBatchMs bounds what it adds to a sample's age
    // (0 / 4 / 8 ms: bridge CPU 5.2 / 4.8 / 4.4 % of a core, no client).
    constexpr double kBatchMs = 8.0;
    ReceiveBatching batching(static_cast<int64_t>(kBatchMs * 1e6));
    store.watchers.assign(topics.size(), 0);
    // The page's topics (LiveView) are always read; the others while a client watches them.
    std::vector<bool> always(topics.size(), false);
    std::vector<std::unique_ptr<RawReader>> readers(topics.size());
    for (size_t i = 0; i < topics.size(); ++i) {
      const TopicSpec* t = topics[i];
      store.samples[i].bytes.resize(max_serialized_size(*t));
      always[i] = t == &topics::kTrueState || t == &topics::kReference || t == &topics::kAttitudeSetpoint ||
                  t == &topics::kHealth || t == &topics::kControlStatus || t == &topics::kControlSelect;
    }
    auto update_readers = [&] {
      for (size_t i = 0; i < topics.size(); ++i) {
        const TopicSpec* t = topics[i];
        const bool wanted = always[i] || store.watchers[i] > 0;
        if (wanted && !readers[i]) {
          readers[i] = std::make_unique<RawReader>(raw_rt, raw_rt.topic_name(t->name), t->type_name, max_serialized_size(*t), raw_rt.reader_qos(t->reader_profile), 256,
                                                   t->deadline_ns == topics::kStreamDeadlineNs ? &batching : nullptr);
        } else if (!wanted && readers[i]) {
          readers[i].reset();
          store.samples[i].size = 0;  // no stale sample for the next subscriber
        }
      }
    };
    update_readers();
    auto select_writer = typed_rt.make_writer<::quad::ControlSelect>(topics::kControlSelect);
    auto publish = [&](const bridge::SelectRequest& r) {
      ::quad::ControlSelect m = to_message(r);
      if (!select_writer->publish(m, 0.0)) spdlog::warn("quad/control/select: request {} not written", r.request_id);
      else spdlog::info("published request {}: {} {}{}", r.request_id, r.target, r.law.empty() ? "" : "law " + r.law + " ", r.parameters.empty() ? "" : std::to_string(r.parameters.size()) + " gain(s)");
    };

    net::io_context io(1);
    std::unique_ptr<Server> server;
    try {
      server = std::make_unique<Server>(io, o, channels, store, profile, publish);
    } catch (const boost::system::system_error& e) {
      std::fprintf(stderr, "quad-bridge: cannot listen on %s:%d: %s\n", o.listen.c_str(), o.port, e.what());
      return 1;
    }
    server->start();
    const std::string url = "http://" + o.listen + ":" + std::to_string(server->port()) + "/" + (o.token.empty() ? "" : "?token=" + o.token);
    spdlog::info("serving {} topics on ws://{}:{} (Foxglove) and the page at {} (rate cap {} Hz per channel)", topics.size(),
                 o.listen, server->port(), url, o.rate_cap_hz);
    std::printf("quad-bridge: page at %s\n", url.c_str());
    std::fflush(stdout);
    std::thread io_thread([&] { io.run(); });

    // The DDS side, on the io thread's tick: every sample drained; the
    // newest per channel kept, the page's topics decoded.
    const int64_t started = monotonic_ns();
    double cpu_at = process_cpu_s();
    int64_t cpu_wall_at = started;
    const double cpu_total0 = cpu_at;
    int64_t next_log = started + 10'000'000'000LL;
    std::vector<uint64_t> decoded(topics.size(), 0);  // per channel: the count of the sample the page last took
    auto drain_into_store = [&] {
      for (size_t i = 0; i < readers.size(); ++i) {
        const TopicSpec* t = topics[i];
        if (!readers[i]) continue;
        readers[i]->drain([&](const RawReader::Entry& e) {
          bridge::ChannelSample& s = store.samples[i];
          std::memcpy(s.bytes.data(), e.sample.bytes.data(), e.sample.size);
          s.size = e.sample.size;
          s.receive_ns = e.receive_ns;
          ++s.count;
          const uint8_t* b = e.sample.bytes.data();
          const size_t n = e.sample.size;
          auto feed = [&](auto msg) {
            if (!cdr::decode_cdr(b, n, &msg)) { ++store.undecodable; return; }
            if constexpr (std::is_same_v<decltype(msg), ::quad::ControlSelect>) store.selects.push_back(from_message(msg));
            else if constexpr (std::is_same_v<decltype(msg), ::quad::ControlStatus>) {
              store.live.on(msg);
              store.outcomes.push_back({msg.last_request_id(), msg.controller().to_string(), msg.last_result().to_string(), msg.last_request_ok()});
            } else store.live.on(msg);
          };
          if (t == &topics::kHealth) feed(::quad::Health{});
          else if (t == &topics::kControlStatus) feed(::quad::ControlStatus{});
          else if (t == &topics::kControlSelect) feed(::quad::ControlSelect{});
        });
      }
      // The plotted streams: their newest sample only (decoding 3 kHz would be the bridge's largest cost).
      // (A sample already decoded is not decoded again.)
      auto newest = [&](size_t i, auto msg) {
        const bridge::ChannelSample& s = store.samples[i];
        if (s.count == decoded[i]) return;
        decoded[i] = s.count;
        if (cdr::decode_cdr(s.bytes.data(), s.size, &msg)) store.live.on(msg);
      };
      for (size_t i = 0; i < topics.size(); ++i) {
        if (topics[i] == &topics::kTrueState) newest(i, ::quad::TrueState{});
        else if (topics[i] == &topics::kReference) newest(i, ::quad::Reference{});
        else if (topics[i] == &topics::kAttitudeSetpoint) newest(i, ::quad::AttitudeSetpoint{});
      }
    };
    net::post(io, [&] {
      server->start_ticks([&](int64_t now) {
        update_readers();
        drain_into_store();
        if (now - cpu_wall_at >= 1'000'000'000) {
          const double cpu = process_cpu_s();
          server->set_cpu_percent(100.0 * (cpu - cpu_at) / ((now - cpu_wall_at) * 1e-9));
          cpu_at = cpu;
          cpu_wall_at = now;
        }
        if (now >= next_log) {
          next_log += 10'000'000'000LL;
          spdlog::info("clients {} | sent {} | dropped by the rate cap {} | CPU {:.1f} % of one core", server->clients(), server->sent(),
                       server->dropped(), server->cpu_percent());
        }
      });
    });
    while (!cli::stop_requested() && !(o.duration_s > 0 && monotonic_ns() - started > static_cast<int64_t>(o.duration_s * 1e9)))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const double wall_s = (monotonic_ns() - started) * 1e-9;
    const double cpu_avg = 100.0 * (process_cpu_s() - cpu_total0) / std::max(wall_s, 1e-9);
    std::promise<std::string> summary;
    net::post(io, [&] {
      summary.set_value(fmt::format("{} clients now; sent {} messages, {} dropped by the rate cap; a sample's age at its write p50 {:.1f} ms, "
                                    "p99 {:.1f} ms; tick {:.1f} Hz, lateness p99 {:.0f} us, {} skipped",
                                    server->clients(), server->sent(), server->dropped(), server->age().p50_us * 1e-3,
                                    server->age().p99_us * 1e-3, server->ticks() / std::max(wall_s, 1e-9), server->lateness().p99_us,
                                    server->skipped()));
    });
    const std::string line = summary.get_future().get();
    io.stop();
    io_thread.join();
    spdlog::info("summary: {:.1f} s, CPU {:.1f} % of one core; {}{}", wall_s, cpu_avg, line,
                 store.undecodable ? fmt::format(", {} undecodable samples", store.undecodable) : std::string());
    server.reset();
    readers.clear();
    typed_rt.destroy(select_writer);
    return 0;
  } catch (const RuntimeError& e) {
    std::fprintf(stderr, "quad-bridge: %s\n", e.what());
    return 2;
  }
}
