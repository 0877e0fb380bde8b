// quad-bridge's server (bridge_server.hpp): the page and the protocol's
// connections, on the io thread.
#include "bridge_server.hpp"

#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <sys/resource.h>

#include <optional>

#include "bridge_page.hpp"
#include "cdr/cdr.hpp"

namespace quad::bridge {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using dds::monotonic_ns;
using dds::wall_ns;

// One WebSocket client: its protocol connection, one write in flight at a time.
class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(tcp::socket socket, Server& server, Connection connection)
      : ws_(std::move(socket)), server_(server), connection_(std::move(connection)) {}
  void start(http::request<http::string_body> request, const std::string& subprotocol);
  void flush();
  void close(const std::string& why = "");
  Connection& connection() { return connection_; }
  bool open() const { return open_; }

 private:
  void read();
  websocket::stream<beast::tcp_stream> ws_;
  Server& server_;
  Connection connection_;
  beast::flat_buffer in_;
  std::string out_;
  bool writing_ = false, open_ = false;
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
    parser_->body_limit(kMaxClientMessageBytes);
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
    if (!token_ok(target, std::string(req[http::field::authorization]), server_.options().token))
      return respond(req, http::status::unauthorized, "text/plain", "401: this bridge needs ?token=... (quad-bridge --token)\n");
    if (websocket::is_upgrade(req)) {
      const std::string sp = choose_subprotocol(std::string(req[http::field::sec_websocket_protocol]));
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
    if (path == "/" || path == "/index.html") return respond(req, http::status::ok, "text/html; charset=utf-8", kPageHtml);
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

Server::Server(net::io_context& io, const ServerOptions& o, std::vector<Channel> channels, Store& store,
       const Profile& profile, std::function<void(const SelectRequest&)> publish)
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

Server::~Server() = default;

void Server::add(std::shared_ptr<Client> c) { clients_.push_back(std::move(c)); }

uint64_t Server::sent() const {
  uint64_t n = sent_gone_;
  for (const auto& c : clients_) n += c->connection().sent();
  return n;
}

uint64_t Server::dropped() const {
  uint64_t n = dropped_gone_;
  for (const auto& c : clients_) n += c->connection().dropped();
  return n;
}

void Server::remove(Client* c) {
  for (auto it = clients_.begin(); it != clients_.end(); ++it)
    if (it->get() == c) { sent_gone_ += c->connection().sent(); dropped_gone_ += c->connection().dropped(); clients_.erase(it); break; }
  count_watchers();
}
void Server::count_watchers() {
  std::vector<int> n(store_.samples.size(), 0);
  for (const auto& c : clients_)
    for (const auto& sub : c->connection().subscriptions())
      if (sub.channel >= 1 && sub.channel <= n.size()) ++n[sub.channel - 1];
  store_.watchers = n;
}

std::string Server::stats_json() const {
  uint64_t received = 0;  // samples of every topic read so far
  for (const auto& c : store_.samples) received += c.count;
  nlohmann::json j = {{"clients", clients()}, {"received", received}, {"sent", sent()}, {"dropped", dropped()}, {"cpu_percent", cpu_percent_},
                      {"rate_cap_hz", options_.rate_cap_hz}, {"tick_lateness_p99_us", lateness_.stats().p99_us},
                      {"age_at_write_p50_us", age_.stats().p50_us}, {"age_at_write_p99_us", age_.stats().p99_us}};
  return j.dump();
}

void Server::note_write(const std::string& frame) {
  cdr::RawHeader h;
  const auto* payload = reinterpret_cast<const uint8_t*>(frame.data()) + 13;
  if (frame.size() > 13 && cdr::parse_header(payload, frame.size() - 13, &h)) age_.add((monotonic_ns() - h.stamp_ns) * 1e-3);
}

double process_cpu_s() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void Server::measure_cpu(int64_t now) {
  if (cpu_at_s_ < 0) {
    cpu_at_s_ = process_cpu_s();
    cpu_wall_at_ns_ = now;
    next_log_ns_ = now + 10'000'000'000LL;
  }
  if (now - cpu_wall_at_ns_ >= 1'000'000'000) {
    const double cpu = process_cpu_s();
    cpu_percent_ = 100.0 * (cpu - cpu_at_s_) / ((now - cpu_wall_at_ns_) * 1e-9);
    cpu_at_s_ = cpu;
    cpu_wall_at_ns_ = now;
  }
  if (now >= next_log_ns_) {
    next_log_ns_ += 10'000'000'000LL;
    spdlog::info("clients {} | sent {} | dropped by the rate cap {} | CPU {:.1f} % of one core", clients(), sent(), dropped(), cpu_percent_);
  }
}

std::string Server::summary(double wall_s) const {
  return fmt::format("{} clients now; sent {} messages, {} dropped by the rate cap; a sample's age at its write p50 {:.1f} ms, "
                     "p99 {:.1f} ms; tick {:.1f} Hz, lateness p99 {:.0f} us, {} skipped",
                     clients(), sent(), dropped(), age().p50_us * 1e-3, age().p99_us * 1e-3, ticks() / std::max(wall_s, 1e-9),
                     lateness().p99_us, skipped());
}

void Server::start_ticks(std::function<void(int64_t)> dds_side) {
  dds_side_ = std::move(dds_side);
  schedule(monotonic_ns());
}

void Server::schedule(int64_t at_ns) {
  next_tick_ns_ = at_ns;
  tick_.expires_after(std::chrono::nanoseconds(std::max<int64_t>(0, at_ns - monotonic_ns())));
  tick_.async_wait([this](beast::error_code ec) {
    if (ec) return;
    const int64_t now = monotonic_ns();
    lateness_.add((now - next_tick_ns_) * 1e-3);
    ++ticks_;
    dds_side_(now);
    pass(now);
    measure_cpu(now);
    int64_t next = next_tick_ns_ + kTickNs;
    const int64_t after = monotonic_ns();
    if (next <= after) {  // overran or stalled: on from now, not a burst
      skipped_ += static_cast<uint64_t>((after - next) / kTickNs) + 1;
      next = after + kTickNs;
    }
    schedule(next);
  });
}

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
    Connection& s = c.connection();
    for (const auto& o : outcomes) s.on_outcome(o.id, o.controller, o.ok, o.reason);
    s.expire(now);
    for (size_t i = 0; i < store_.samples.size(); ++i)
      if (store_.samples[i].count && store_.samples[i].size) s.offer(channels_[i].id, store_.samples[i], now);
    if (live_.count) s.offer(channels_[live_index_].id, live_, now);
    ++it;  // before flush: a failed write may remove the client
    if (s.overflowed()) { spdlog::warn("a client left {} replies unread: disconnected", kMaxTextBacklog); c.close(); continue; }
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
    Actions actions;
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

}  // namespace quad::bridge
