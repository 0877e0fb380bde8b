// quad-bridge's server: HTTP (the page, /stats.json) and the Foxglove
// WebSocket protocol (bridge_protocol.hpp) on one port, on one io thread.
// No DDS: the DDS side (bridge_feed.hpp) fills the Store on the server's tick.
#pragma once
#include <boost/asio.hpp>

#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <string>
#include <vector>

#include "bridge_protocol.hpp"
#include "common/histogram.hpp"
#include "common/params.hpp"
#include "dds/clock.hpp"
#include "live_view.hpp"

namespace quad::bridge {

struct ServerOptions {
  std::string listen = "127.0.0.1", token;
  int port = 8765, max_clients = 8;
  double rate_cap_hz = 50.0;
};

// What the DDS side hands the clients: the io thread's alone (its tick drains
// the readers into it, then passes it on), so it needs no lock.
struct Store {
  std::vector<ChannelSample> samples;  // per channel index: the newest
  LiveView live;
  std::vector<SelectRequest> selects;  // seen on quad/control/select since the last pass
  struct Outcome { uint32_t id; std::string controller, reason; bool ok; };
  std::vector<Outcome> outcomes;               // answers seen on quad/control/status
  uint64_t undecodable = 0;
  // Per channel: the clients subscribed (set by the io thread). A topic
  // nobody watches and the page does not need has no reader: receiving a
  // 1 kHz stream is the bridge's largest cost.
  std::vector<int> watchers;
};

// This process's CPU time so far (user + system) [s].
double process_cpu_s();

class Client;

class Server {
 public:
  Server(boost::asio::io_context& io, const ServerOptions& o, std::vector<Channel> channels, Store& store,
         const Profile& profile, std::function<void(const SelectRequest&)> publish);
  ~Server();
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  void start() { accept(); }
  const std::vector<Channel>& channels() const { return channels_; }
  const GainBook& gains() const { return gains_; }
  const ServerOptions& options() const { return options_; }
  int clients() const { return static_cast<int>(clients_.size()); }
  uint64_t sent() const;
  uint64_t dropped() const;
  bool admit() const { return clients() < options_.max_clients; }
  void add(std::shared_ptr<Client> c);
  void remove(Client* c);
  // The subscriptions per channel, for the DDS side's readers.
  void count_watchers();
  void act(const Actions& a) {
    for (const auto& r : a.publish) publish_(r);  // a DDS write, outside every lock of ours
  }
  Connection new_connection() { return Connection(&channels_, &gains_, options_.rate_cap_hz); }
  const std::string& session_id() const { return session_id_; }
  // The process's CPU over the last second [% of one core], measured on the tick.
  double cpu_percent() const { return cpu_percent_; }
  // The end-of-run line: clients, messages sent and dropped, sample age, tick rate.
  std::string summary(double wall_s) const;
  std::string stats_json() const;
  HistogramStats lateness() const { return lateness_.stats(); }
  // A CDR sample's age as its write starts: publish stamp (its header) to now.
  void note_write(const std::string& frame);
  HistogramStats age() const { return age_.stats(); }

 // The one 100 Hz tick, on absolute times: the DDS side's work (its readers,
  // their drain into the store), then the newest samples to the due
  // subscriptions, the live channel at 20 Hz, answers to their requests. One
  // thread for both: on this VM a wake-up costs more than the work.
  void start_ticks(std::function<void(int64_t)> dds_side);
  uint64_t ticks() const { return ticks_; }
  uint64_t skipped() const { return skipped_; }

 private:
  static constexpr int64_t kTickNs = 10'000'000;  // a sample waits at most this for its pass
  void accept();
  void schedule(int64_t at_ns);
  void measure_cpu(int64_t now);
  void pass(int64_t now);

  boost::asio::io_context& io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  ServerOptions options_;
  std::vector<Channel> channels_;
  Store& store_;
  std::function<void(const SelectRequest&)> publish_;
  std::string session_id_;
  GainBook gains_;
  std::list<std::shared_ptr<Client>> clients_;
  uint64_t sent_gone_ = 0, dropped_gone_ = 0, passes_ = 0;
  size_t live_index_ = 0;
  double cpu_percent_ = 0.0, cpu_at_s_ = -1.0;
  int64_t cpu_wall_at_ns_ = 0, next_log_ns_ = 0;
  LatencyHistogram lateness_, age_;
  boost::asio::steady_timer tick_{io_};
  std::function<void(int64_t)> dds_side_;
  int64_t next_tick_ns_ = 0;
  uint64_t ticks_ = 0, skipped_ = 0;
  ChannelSample live_;
};

}  // namespace quad::bridge
