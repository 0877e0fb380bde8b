// The DDS runtime layer against a real Fast DDS: deadlines, the XML profile
// being the one loaded, latency, the periodic loop, and bad input.
#include <fnmatch.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/time.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "dds/clock.hpp"
#include "dds/node.hpp"
#include "dds/periodic_loop.hpp"
#include "dds/pi_mutex.hpp"
#include "dds/raw_reader.hpp"
#include "dds/runtime.hpp"
#include "dds/send_timeout_shim.hpp"
#include "dds/stall_log.hpp"
#include "dds/tick_filter.hpp"

using namespace quad;
using namespace quad::dds;

namespace {
// A domain id of this test process's own (tests may run in parallel).
int test_domain(int offset) { return 150 + (static_cast<int>(getpid()) * 7 + offset) % 80; }

RuntimeConfig config(int offset) {
  RuntimeConfig rc;
  rc.domain_id = test_domain(offset);
  return rc;
}

void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

template <typename Pred> bool wait_until(Pred p, int timeout_ms) {
  for (int i = 0; i < timeout_ms / 10; ++i) { if (p()) return true; sleep_ms(10); }
  return p();
}
}  // namespace

TEST_CASE("discovery: a participant above maxInitialPeersRange still meets the others through its own announcements") {
  // quad_qos.xml keeps the range small (each participant announces itself to
  // every port in it once a second: docs/realtime.md#scheduling); the one created
  // after range others has an id outside it, so nobody announces to it first.
  std::vector<std::unique_ptr<Runtime>> rts;
  rts.push_back(std::make_unique<Runtime>(config(11)));
  const auto& transports = rts.front()->participant()->get_qos().transport().user_transports;
  REQUIRE(transports.size() == 1);
  const uint32_t range = transports.front()->max_initial_peers_range();
  INFO("maxInitialPeersRange " << range);
  CHECK(range >= 11);  // the largest deployment: 11 processes with the standbys
  CHECK(range < 64);
  while (rts.size() < range + 1) rts.push_back(std::make_unique<Runtime>(config(11)));
  Runtime& outside = *rts.back();
  Runtime& first = *rts.front();
  auto writer = outside.make_writer<AttitudeSetpoint>(topics::kAttitudeSetpoint, {10});
  auto reader = first.make_reader<AttitudeSetpoint>(topics::kAttitudeSetpoint);
  auto back_writer = first.make_writer<Reference>(topics::kReference);
  auto back_reader = outside.make_reader<Reference>(topics::kReference);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0 && back_writer->matched() > 0 &&
                                  back_reader->matched() > 0; }, 10000));
  AttitudeSetpoint sp;
  Reference ref;
  for (int i = 0; i < 20 && (reader->received() == 0 || back_reader->received() == 0); ++i) {
    writer->publish(sp, 0.0);
    back_writer->publish(ref, 0.0);
    sleep_ms(20);
  }
  CHECK(reader->received() > 0);
  CHECK(back_reader->received() > 0);
  outside.destroy(writer);
  first.destroy(reader);
  first.destroy(back_writer);
  outside.destroy(back_reader);
}

TEST_CASE("the XML profile is the one loaded: QoS read back from the entities") {
  Runtime rt(config(1));
  auto stream = rt.make_reader<MeasuredState>(topics::kMeasuredState);
  auto ref = rt.make_reader<Reference>(topics::kReference);
  auto sp = rt.make_reader<AttitudeSetpoint>(topics::kAttitudeSetpoint);
  auto cmd_w = rt.make_writer<ActuatorCmd>(topics::kActuatorCmd, {42});
  auto cmd_r = rt.make_reader<ActuatorCmd>(topics::kActuatorCmd);
  const auto sq = stream->raw()->get_qos();
  // The 1 kHz streams: no DDS deadline (its per-sample re-arm wakes Fast DDS's
  // event thread), our gap check at the documented 3 ms.
  CHECK(sq.deadline().period == eprosima::fastrtps::c_TimeInfinite);
  CHECK_FALSE(stream->dds_deadline());
  CHECK(stream->deadline_ns() == 3000000);
  CHECK(sq.reliability().kind == fdds::BEST_EFFORT_RELIABILITY_QOS);
  // The slower topics keep a DDS deadline, compensated for the whole-ms re-arm.
  CHECK(ref->raw()->get_qos().deadline().period.nanosec == 20900000u);
  CHECK(ref->dds_deadline());
  CHECK(ref->deadline_ns() == 20000000);
  CHECK(sp->raw()->get_qos().deadline().period.nanosec == 10900000u);
  CHECK(sp->deadline_ns() == 10000000);
  CHECK(ref->raw()->get_qos().durability().kind == fdds::TRANSIENT_LOCAL_DURABILITY_QOS);
  const auto cq = cmd_r->raw()->get_qos();
  CHECK(cq.ownership().kind == fdds::SHARED_OWNERSHIP_QOS);  // the readers choose the owner (docs/fault-tolerance.md#hot-standby)
  CHECK(cq.liveliness().kind == fdds::AUTOMATIC_LIVELINESS_QOS);  // no per-sample liveliness timer
  CHECK(cq.deadline().period == eprosima::fastrtps::c_TimeInfinite);
  CHECK(cmd_r->deadline_ns() == 3000000);
  CHECK(cmd_w->ownership_strength() == 42u);
  CHECK(cmd_w->set_ownership_strength(7));
  CHECK(cmd_w->ownership_strength() == 7u);
  rt.destroy(stream); rt.destroy(ref); rt.destroy(sp); rt.destroy(cmd_w); rt.destroy(cmd_r);
}

TEST_CASE("a QoS deadline out of step with the documented one is refused") {
  // (Fast DDS keeps the first XML file's profiles per process, so the check is
  // exercised directly: make_writer / make_reader call it with the profile's period.)
  using eprosima::fastrtps::Duration_t;
  CHECK_NOTHROW(check_dds_deadline(topics::kReference, Duration_t(0, 20900000u), "reference_writer"));
  CHECK_NOTHROW(check_dds_deadline(topics::kMeasuredState, eprosima::fastrtps::c_TimeInfinite, "stream_reader"));
  try {
    check_dds_deadline(topics::kReference, Duration_t(0, 30900000u), "reference_writer");
    FAIL("a 30 ms DDS deadline for the 20 ms reference was accepted");
  } catch (const RuntimeError& e) {
    CHECK(std::string(e.what()).find("documented deadline is 20 ms") != std::string::npos);
  }
  // An uncompensated 3 ms would fire at gaps over ~2 ms: refused too.
  CHECK_THROWS_AS(check_dds_deadline(topics::kMeasuredState, Duration_t(0, 3000000u), "stream_reader"), RuntimeError);
}

TEST_CASE("exclusive topic: the reader applies the strongest live writer only, and hands over on its silence") {
  Runtime active_rt(config(7)), standby_rt(config(7)), plant_rt(config(7));
  auto active = active_rt.make_writer<ActuatorCmd>(topics::kActuatorCmd, {10});
  auto standby = standby_rt.make_writer<ActuatorCmd>(topics::kActuatorCmd, {1});
  auto reader = plant_rt.make_reader<ActuatorCmd>(topics::kActuatorCmd);
  REQUIRE(wait_until([&] { return reader->matched() == 2 && active->matched() > 0 && standby->matched() > 0; }, 5000));
  ActuatorCmd a, b, got;
  a.instance("active");
  b.instance("standby");
  std::atomic<bool> active_on{true}, stop{false};
  std::thread pub([&] {
    PeriodicLoop loop(1000.0);
    loop.run(stop, [&](int64_t) {
      if (active_on) active->publish(a, 0.0);
      standby->publish(b, 0.0);
    });
  });
  sleep_ms(500);
  uint64_t from_standby = 0, samples = 0;
  for (int i = 0; i < 200; ++i) {  // what the plant's loop sees
    bool fresh = false;
    if (reader->latest(got, &fresh) && fresh) { ++samples; from_standby += std::string(got.instance().c_str()) == "standby"; }
    sleep_ms(1);
  }
  const uint64_t changes_before = reader->owner_changes();
  active_on = false;  // the active dies
  sleep_ms(100);
  reader->latest(got);
  const std::string after = got.instance().c_str();
  stop = true;
  pub.join();
  INFO("samples seen " << samples << ", of them the standby's " << from_standby << "; ignored " << reader->not_owner());
  CHECK(samples > 50);
  CHECK(from_standby == 0);              // the weaker writer's samples never reach the loop
  CHECK(reader->not_owner() > 300);      // though they arrive
  CHECK(changes_before == 0);
  CHECK(after == "standby");             // the hand-over on the active's silence
  CHECK(reader->owner_changes() == 1);
  CHECK(got.ownership_strength() == 1u); // stamped by the writer
  active_rt.destroy(active); standby_rt.destroy(standby); plant_rt.destroy(reader);
}

TEST_CASE("DDS deadline (200 Hz setpoint, 10 ms): misses only while the writer pauses") {
  Runtime pub_rt(config(2)), sub_rt(config(2));
  auto writer = pub_rt.make_writer<AttitudeSetpoint>(topics::kAttitudeSetpoint, {10});
  auto reader = sub_rt.make_reader<AttitudeSetpoint>(topics::kAttitudeSetpoint);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0; }, 5000));
  std::atomic<bool> paused{false}, stop{false};
  std::thread pub([&] {
    apply_realtime({true, 70});  // best effort: falls back silently where not permitted
    PeriodicLoop loop(200.0);
    AttitudeSetpoint m;
    loop.run(stop, [&](int64_t) { if (!paused) writer->publish(m, 0.0); });
  });
  sleep_ms(500);  // warm-up
  const uint64_t m0 = reader->requested_deadline_missed();
  const uint64_t g0 = reader->gap_deadline_missed();
  sleep_ms(2000);
  const uint64_t m1 = reader->requested_deadline_missed();
  const uint64_t g1 = reader->gap_deadline_missed();
  paused = true;
  sleep_ms(500);
  const uint64_t m2 = reader->requested_deadline_missed();
  const int64_t resumed_ns = monotonic_ns();
  paused = false;
  sleep_ms(300);
  const uint64_t m3 = reader->requested_deadline_missed();
  sleep_ms(1500);
  const uint64_t m4 = reader->requested_deadline_missed();
  stop = true;
  pub.join();
  // No probe here: every miss is software's, and the pause is among the
  // recorded ones, ending with the first sample after the resume.
  bool pause_recorded = false;
  for (const GapEvent& e : reader->software_gaps())
    pause_recorded |= e.gap_ns > 400000000 && e.arrival_ns >= resumed_ns && e.arrival_ns < resumed_ns + 100000000;
  CHECK(pause_recorded);
  INFO("misses: running " << m1 - m0 << " (our gap check: " << g1 - g0 << " real gaps), paused " << m2 - m1
                            << ", resumed " << m4 - m3);
  // Relative, not tuned to a machine: 2 s of running miss fewer deadlines
  // than the 0.5 s pause (50 expired periods), and after the resume the
  // misses stop growing (far fewer in 1.5 s than in the pause).
  CHECK(m2 - m1 >= 25);
  CHECK(m1 - m0 < m2 - m1);
  CHECK(4 * (m4 - m3) < m2 - m1);
  // Our gap check counts the pause once, as one gap of ~500 ms (DDS counts
  // every expired period while it lasts).
  const uint64_t g4 = reader->gap_deadline_missed();
  INFO("gap misses over the pause and after " << g4 - g1);
  CHECK(g4 - g1 >= 1);
  CHECK(reader->gaps().max_us >= 400000.0);
  pub_rt.destroy(writer);
  sub_rt.destroy(reader);
}

TEST_CASE("1 kHz stream without a DDS deadline: our checks on both sides count a writer's pause once") {
  Runtime pub_rt(config(3)), sub_rt(config(3));
  auto writer = pub_rt.make_writer<MeasuredState>(topics::kMeasuredState);
  auto reader = sub_rt.make_reader<MeasuredState>(topics::kMeasuredState);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0; }, 5000));
  std::atomic<bool> paused{false}, stop{false};
  std::thread pub([&] {
    apply_realtime({true, 70});
    PeriodicLoop loop(1000.0);
    MeasuredState m;
    loop.run(stop, [&](int64_t) { if (!paused) writer->publish(m, 0.0); });
  });
  sleep_ms(500);
  const uint64_t g0 = reader->gap_deadline_missed(), w0 = writer->offered_deadline_missed();
  paused = true;
  sleep_ms(300);
  paused = false;
  sleep_ms(1500);
  const uint64_t g1 = reader->gap_deadline_missed(), w1 = writer->offered_deadline_missed();
  stop = true;
  pub.join();
  INFO("reader gap misses " << g1 - g0 << ", writer's own " << w1 - w0 << ", Fast DDS " << reader->requested_deadline_missed());
  CHECK(reader->requested_deadline_missed() == 0);  // Fast DDS does not monitor it
  CHECK(g1 - g0 >= 1);   // the 300 ms pause (and whatever gaps the machine adds: counted, not judged)
  CHECK(w1 - w0 >= 1);   // the writer's own offered-deadline check: the same pause
  CHECK(reader->gaps().max_us >= 250000.0);
  CHECK(reader->received() > 1200);
  const auto lat = reader->latency();
  CHECK(lat.count == reader->received());
  CHECK(lat.p50_us > 0);
  CHECK(lat.p50_us < 5000);
  pub_rt.destroy(writer);
  sub_rt.destroy(reader);
}

TEST_CASE("tick selection: one plant tick in N by plant time, by count before the flight") {
  CHECK(tick_selected(0.005, 7, 1000, 5));
  CHECK_FALSE(tick_selected(0.006, 7, 1000, 5));
  CHECK(tick_selected(0.0100000001, 3, 1000, 5));  // rounding of the plant's double time
  CHECK(tick_selected(0.0099999999, 3, 1000, 5));
  CHECK_FALSE(tick_selected(0.011, 10, 1000, 10));
  CHECK(tick_selected(0.020, 11, 1000, 10));
  CHECK(tick_selected(0.004, 1, 2000, 2));          // a 500 Hz plant, every 2nd tick: 4 ms
  CHECK_FALSE(tick_selected(0.002, 1, 2000, 2));
  CHECK(tick_selected(0.0, 10, 1000, 5));           // before the flight: by seq
  CHECK_FALSE(tick_selected(0.0, 11, 1000, 5));
  CHECK(tick_selected(0.123, 1, 1000, 1));          // N = 1: everything
  CHECK(tick_selected(0.011, 3, 1000, 5, 1));       // one tick into each group of 5
  CHECK_FALSE(tick_selected(0.010, 3, 1000, 5, 1));
  CHECK(tick_selected(std::nan(""), 1, 1000, 5));   // not ours to judge (the reader rejects it)
}

TEST_CASE("decimated reader: the writer sends one plant tick in 5 to it and every sample to the others") {
  Runtime pub_rt(config(5)), sub_rt(config(5)), full_rt(config(5));
  auto writer = pub_rt.make_writer<MeasuredState>(topics::kMeasuredState);
  ReaderOptions every5;
  every5.take_every = 5;
  every5.tick_us = 1000;
  auto decimated = sub_rt.make_reader<MeasuredState>(topics::kMeasuredState, every5);
  auto full = full_rt.make_reader<MeasuredState>(topics::kMeasuredState);
  decimated->enable_queue(4096);
  REQUIRE(wait_until([&] { return writer->matched() == 2 && decimated->matched() > 0 && full->matched() > 0; }, 5000));
  CHECK(decimated->deadline_ns() == 15000000);  // 3 ms for the 1 kHz stream, 15 ms for the 200 Hz one it sees
  sleep_ms(300);  // the writer learns the reader's filter with discovery
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> written{0}, evaluated_in_write{0};
  std::thread pub([&] {
    PeriodicLoop loop(1000.0);
    MeasuredState m;
    uint64_t tick = 0;
    loop.run(stop, [&](int64_t) {
      if (tick >= 2000) return;
      ++tick;
      writer->publish(m, tick * 1e-3);  // the plant's clock: 1 ms a tick
      written = tick;
    });
    evaluated_in_write = tick_filter_evaluations_on_this_thread();
  });
  REQUIRE(wait_until([&] { return written.load() >= 2000; }, 10000));
  sleep_ms(200);
  stop = true;
  pub.join();
  uint64_t got = 0, off_tick = 0;
  decimated->drain([&](const MeasuredState& s, int64_t) {
    ++got;
    if (std::llround(s.hdr().sim_time() * 1000.0) % 5 != 0) ++off_tick;
  });
  INFO("decimated got " << got << ", full " << full->received() << ", evaluations in the writer's thread "
                        << evaluated_in_write.load());
  CHECK(off_tick == 0);
  CHECK(got >= 380);  // 400 selected ticks, this VM's loss generously
  CHECK(got <= 400);
  CHECK(full->received() >= 1900);
  // Filtered at the writer: the filter ran inside the writer's write calls.
  CHECK(evaluated_in_write.load() >= 1900);
  CHECK(decimated->lost() == 0);  // its seq steps of 5 are by design
  pub_rt.destroy(writer);
  sub_rt.destroy(decimated);
  full_rt.destroy(full);
}

TEST_CASE("batched reception (the recorder's): every sample arrives, a few wake-ups for many samples") {
  // By UDP, as between processes: within one process Fast DDS would hand the
  // sample to the reader in the writer's own thread (intraprocess delivery).
  // Off before the participants exist: switched after them (while their
  // discovery ran, which Fast DDS also delivers intraprocess), the two
  // endpoints did not match within 5 s in 2 runs of ~25, most likely
  // discovery endpoints matched as local whose delivery the switch then cut.
  using eprosima::fastrtps::xmlparser::XMLProfileManager;
  eprosima::fastrtps::LibrarySettingsAttributes library = XMLProfileManager::library_settings();
  const auto intraprocess_before = library.intraprocess_delivery;
  library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  XMLProfileManager::library_settings(library);
  struct RestoreIntraprocess {  // also when a REQUIRE ends the test early
    eprosima::fastrtps::LibrarySettingsAttributes settings;
    ~RestoreIntraprocess() { XMLProfileManager::library_settings(settings); }
  } restore{[&] { auto l = library; l.intraprocess_delivery = intraprocess_before; return l; }()};
  Runtime pub_rt(config(6)), raw_rt(config(6));
  auto writer = pub_rt.make_writer<MeasuredState>(topics::kMeasuredState);
  auto imu_writer = pub_rt.make_writer<Imu>(topics::kImu);
  ReceiveBatching batching(4'000'000);  // 4 ms, the default
  RawReader raw(raw_rt, topics::kMeasuredState.name, "quad::MeasuredState", 512,
                raw_rt.reader_qos(topics::kMeasuredState.reader_profile), 8192, &batching);
  RawReader raw_imu(raw_rt, topics::kImu.name, "quad::Imu", 512, raw_rt.reader_qos(topics::kImu.reader_profile), 8192,
                    &batching);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && imu_writer->matched() > 0; }, 5000));
  sleep_ms(200);
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> written{0};
  std::thread pub([&] {
    apply_realtime({true, 70});
    PeriodicLoop loop(1000.0);
    MeasuredState m;
    Imu imu;
    loop.run(stop, [&](int64_t) {
      if (written >= 2000) return;
      writer->publish(m, 0.0);
      imu_writer->publish(imu, 0.0);
      ++written;
    });
  });
  REQUIRE(wait_until([&] { return written.load() >= 2000; }, 10000));
  sleep_ms(100);  // the last batch
  stop = true;
  pub.join();
  uint64_t got = 0, got_imu = 0, batches = 0;
  int64_t last_receive = 0;
  raw.drain([&](const RawReader::Entry& e) {
    ++got;
    if (e.receive_ns - last_receive > 1'000'000) ++batches;  // receive times cluster: one cluster a batch
    last_receive = e.receive_ns;
  });
  raw_imu.drain([&](const RawReader::Entry&) { ++got_imu; });
  INFO("received " << got << " + " << got_imu << " of 2000 + 2000, " << batching.sleeps() << " pauses, " << batches
                   << " receive clusters");
  CHECK(got >= 1990);  // best effort on loopback: nothing lost to the pauses (the socket holds them)
  CHECK(got_imu >= 1990);
  CHECK(raw.dropped() == 0);
  CHECK(batching.sleeps() >= 200);   // ~2 s / (4 ms + 1 ms awake): ~400
  CHECK(batching.sleeps() <= 600);
  CHECK(batches <= 700);              // not one cluster per sample (2000)
}

TEST_CASE("our gap check: a writer with ten known 8 ms gaps at 1 kHz is counted at the documented 3 ms") {
  Runtime pub_rt(config(4)), sub_rt(config(4));
  auto writer = pub_rt.make_writer<MeasuredState>(topics::kMeasuredState);
  auto reader = sub_rt.make_reader<MeasuredState>(topics::kMeasuredState);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0; }, 5000));
  std::atomic<bool> stop{false};
  std::thread pub([&] {
    apply_realtime({true, 70});
    PeriodicLoop loop(1000.0);
    MeasuredState m;
    long tick = 0;
    loop.run(stop, [&](int64_t) {
      ++tick;
      const long phase = tick % 150;  // every 150 ticks: 7 ticks silent, an 8 ms gap
      if (tick > 300 && tick <= 300 + 10 * 150 && phase < 7) return;
      writer->publish(m, 0.0);
    });
  });
  sleep_ms(250);
  const uint64_t before = reader->gap_deadline_missed();
  sleep_ms(1500 + 300);  // the ten gaps
  const uint64_t after = reader->gap_deadline_missed();
  stop = true;
  pub.join();
  INFO("gap misses " << after - before << ", gap p99 " << reader->gaps().p99_us << " us, max " << reader->gaps().max_us);
  CHECK(after - before >= 10);
  // Far fewer than one a sample (1,800): the period itself is no gap. What the
  // machine's own stalls add is counted, not judged.
  CHECK(after - before < 180);
  CHECK(reader->gaps().max_us >= 7000.0);
  CHECK(reader->gaps().p50_us < 2000.0);
  pub_rt.destroy(writer);
  sub_rt.destroy(reader);
}

TEST_CASE("seq gaps count as loss, the slot holds the newest sample") {
  Runtime rt(config(3));
  auto writer = rt.make_writer<Reference>(topics::kReference);
  auto reader = rt.make_reader<Reference>(topics::kReference);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0; }, 5000));
  Reference r;
  for (int i = 0; i < 3; ++i) { r.yaw(i); writer->publish(r, i); sleep_ms(5); }  // seq 1, 2, 3
  r.yaw(9.0);
  r.hdr().seq(6);  // seq 4 and 5 never sent
  r.hdr().stamp_ns(monotonic_ns());
  writer->raw()->write(&r);
  REQUIRE(wait_until([&] { return reader->received() == 4; }, 2000));
  Reference got;
  bool fresh = false;
  REQUIRE(reader->latest(got, &fresh));
  CHECK(fresh);
  CHECK(got.yaw() == 9.0);
  CHECK(reader->lost() == 2);
  reader->latest(got, &fresh);
  CHECK_FALSE(fresh);
  rt.destroy(writer);
  rt.destroy(reader);
}

// The real clock: the loop's logic is loop_logic_test.cpp's; here only that
// the monotonic clock drives it at its rate and never faster.
TEST_CASE("periodic loop on the monotonic clock: 1 kHz, never faster than nominal") {
  PeriodicLoop loop(1000.0);
  std::atomic<bool> stop{false};
  const int64_t start = monotonic_ns();
  loop.run(stop, [&](int64_t now) { if (now - start >= 500'000'000) stop = true; });
  const LoopStats s = loop.stats();
  CHECK(s.ticks <= 501);               // absolute-time: a late wake-up never adds a tick
  CHECK(s.ticks >= 100);               // it ran (a stalled VM skips, never stops it)
}

TEST_CASE("period error: one late wake-up counts twice, the long interval then the short one") {
  // The loops and the probe share this measure: wake-ups due every 1 ms,
  // the third 300 us late, so intervals of 1.0, 1.3, 0.7, 1.0 ms.
  const int64_t woke_ns[] = {0, 1'000'000, 2'300'000, 3'000'000, 4'000'000};
  std::vector<double> errors_us;
  for (int i = 1; i < 5; ++i) errors_us.push_back(period_error_us(woke_ns[i], woke_ns[i - 1], 1'000'000));
  CHECK(errors_us == std::vector<double>{0.0, 300.0, 300.0, 0.0});
}

TEST_CASE("phased release offsets: after the plant's, the plant at runtime.chain_phase_us, away from the kernel tick") {
  Profile p;
  REQUIRE(p.runtime.trigger == "phased");
  // The default chain: no release at a whole millisecond (where the scheduler
  // tick fires), and no two 1 kHz loops of the chain's CPU released together.
  PeriodicLoop plant(1000.0), sensors(1000.0), observer(1000.0), attitude(1000.0);
  release_phased(plant, p, 0);
  release_phased(sensors, p, p.runtime.sensors_release_us);
  release_phased(observer, p, p.runtime.observer_release_us);
  release_phased(attitude, p, p.runtime.attitude_release_us);
  std::vector<int64_t> phases;
  for (PeriodicLoop* l : {&plant, &sensors, &observer, &attitude}) phases.push_back(l->first_release(7'000'000) % 1'000'000);
  CHECK(phases[0] == p.runtime.chain_phase_us * 1000);
  CHECK(phases[3] - phases[0] == p.runtime.attitude_release_us * 1000);
  for (size_t i = 0; i < phases.size(); ++i) {
    CHECK(phases[i] >= 50'000);  // >= 50 us after the tick's millisecond
    for (size_t j = i + 1; j < phases.size(); ++j) CHECK(std::llabs(phases[i] - phases[j]) >= 100'000);
  }
  // The attitude after the observer: it takes this tick's estimate.
  CHECK(phases[3] > phases[2]);
  // Offsets wrap inside the period; input and timer are not aligned.
  p.runtime.chain_phase_us = 900;
  PeriodicLoop wrapped(1000.0);
  release_phased(wrapped, p, 300);
  CHECK(wrapped.first_release(7'000'000) % 1'000'000 == 200'000);
  p.runtime.trigger = "input";
  PeriodicLoop free_running(1000.0);
  release_phased(free_running, p, 300);
  CHECK(free_running.first_release(7'000'123) == 8'000'123);
}

TEST_CASE("bad input: missing or malformed QoS file, unknown profile, invalid domain") {
  RuntimeConfig rc = config(4);
  rc.qos_file = "/nonexistent/quad_qos.xml";
  CHECK_THROWS_WITH(Runtime(rc), Catch::Contains("not found"));
  const std::string bad = "/tmp/quad_bad_qos_" + std::to_string(getpid()) + ".xml";
  std::ofstream(bad) << "<dds><profiles><participant profile_name=\"x\"><rtps></participant></dds>";
  rc.qos_file = bad;
  CHECK_THROWS_WITH(Runtime(rc), Catch::Contains("malformed"));
  std::remove(bad.c_str());
  rc = config(4);
  rc.participant_profile = "no_such_profile";
  CHECK_THROWS_WITH(Runtime(rc), Catch::Contains("no_such_profile"));
  rc = config(4);
  rc.domain_id = 500;
  CHECK_THROWS_WITH(Runtime(rc), Catch::Contains("domain id 500"));
  setenv("QUAD_DOMAIN_ID", "abc", 1);
  CHECK_THROWS_WITH(domain_id_from_env(0), Catch::Contains("QUAD_DOMAIN_ID"));
  setenv("QUAD_DOMAIN_ID", "12", 1);
  CHECK(domain_id_from_env(0) == 12);
  unsetenv("QUAD_DOMAIN_ID");
  CHECK(domain_id_from_env(3) == 3);
}

TEST_CASE("rate divider: the diagnostic copies go out at rates.diag_hz of the loop's ticks") {
  quad::dds::RateDivider every10(1000.0, 100.0);
  int fired = 0, first = -1;
  for (int k = 0; k < 1000; ++k)
    if (every10.tick()) { ++fired; if (first < 0) first = k; }
  CHECK(fired == 100);
  CHECK(first == 0);  // the first tick publishes: the recorder sees the instance at once
  quad::dds::RateDivider faster_than_loop(200.0, 1000.0);  // capped at the loop rate
  int all = 0;
  for (int k = 0; k < 50; ++k) all += faster_than_loop.tick();
  CHECK(all == 50);
}

namespace {
// A stall log over test-owned memory, as the probe would have created it.
struct TestStallLog {
  std::unique_ptr<quad::dds::StallLog::Shared> memory = std::make_unique<quad::dds::StallLog::Shared>();
  quad::dds::StallLog log;
  TestStallLog() {
    memory->magic = quad::dds::StallLog::kMagic;
    log.attach(memory.get());
  }
};
}  // namespace

TEST_CASE("stall log: a miss is machine only when a probe stall covers its excess") {
  TestStallLog test;
  quad::dds::StallLog& log = test.log;
  const int64_t ms = 1'000'000;
  // cpu 0 stalled 100-112 ms, cpu 1 stalled 105-108 ms and 200-201 ms; each
  // record is credited with up to 1 ms (its own length at most) before it.
  log.record(0, 100 * ms, 112 * ms);
  log.record(1, 105 * ms, 108 * ms);
  log.record(1, 200 * ms, 201 * ms);
  log.record(1, 300 * ms, 300 * ms + 200'000);  // a 0.2 ms lateness: credited 0.2 ms more
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 13 * ms);   // the longest single-CPU stall time inside
  CHECK(log.stalled_ns(110 * ms, 120 * ms) == 2 * ms);   // partial overlap
  CHECK(log.stalled_ns(150 * ms, 190 * ms) == 0);
  CHECK(log.stalled_ns(195 * ms, 205 * ms) == 2 * ms);
  CHECK(log.stalled_ns(299 * ms, 301 * ms) == 400'000);
  // A 30 ms gap against a 3 ms deadline (excess 27 ms) is not explained by a 12 ms stall ...
  CHECK_FALSE(log.machine_caused(95 * ms, 125 * ms, 27 * ms));
  // ... a 14 ms gap (excess 11 ms) is.
  CHECK(log.machine_caused(99 * ms, 113 * ms, 11 * ms));
  // Lost time (a slowed vCPU the probe timed while on time) counts as logged,
  // no lead-in: 2 ms at 400-402 ms explains an excess of 2 ms, not of 2.5.
  log.record_lost(1, 400 * ms, 402 * ms);
  CHECK(log.stalled_ns(395 * ms, 405 * ms) == 2 * ms);
  CHECK(log.machine_caused(399 * ms, 404 * ms, 2 * ms));
  CHECK_FALSE(log.machine_caused(399 * ms, 404 * ms, 2 * ms + ms / 2));
  // No log (no probe running): never machine.
  quad::dds::StallLog none;
  CHECK_FALSE(none.machine_caused(0, 1000 * ms, 1));
  // The ring keeps the newest kRing records per CPU.
  for (int i = 0; i < quad::dds::StallLog::kRing + 10; ++i) log.record(2, (1000 + 2 * i) * ms, (1001 + 2 * i) * ms);
  CHECK(log.stalled_ns(1000 * ms, 1018 * ms) == 0);  // overwritten (the oldest kept, 1020 ms, credits from 1019)
  const int64_t last = 1000 + 2 * (quad::dds::StallLog::kRing + 9);
  CHECK(log.stalled_ns(last * ms, (last + 1) * ms) == 1 * ms);
}

TEST_CASE("stall log: a stall still going on is credited while the CPU's probe is overdue") {
  TestStallLog test;
  quad::dds::StallLog& log = test.log;
  const int64_t ms = 1'000'000;
  // cpu 1's probe was due at 100 ms and has not run since (its vCPU stalled).
  log.set_next_due(1, 100 * ms);
  CHECK(log.stalled_ns(90 * ms, 100 * ms + 50'000) == 0);  // 50 us overdue: an ordinary wake-up latency
  // 20 ms overdue: credited from 1 ms before it was due, as a late wake-up.
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 21 * ms);
  CHECK(log.stalled_ns(110 * ms, 120 * ms) == 10 * ms);
  // A reader on cpu 0 whose input (from cpu 1) is 20.05 ms apart against a
  // 20 ms deadline, checked while cpu 1 is still stalled: machine.
  CHECK(log.machine_caused(100 * ms, 120 * ms + 50'000, 50'000));
  // The ongoing stall and a record before it count once.
  log.record(1, 98 * ms, 99 * ms + 500'000);  // credited from 97 ms
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 23 * ms);
  // The probe ran again (due at 121 ms): only the record is left ...
  log.set_next_due(1, 121 * ms);
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 2 * ms + 500'000);
  // ... a probe that stopped credits nothing, nor one overdue for over a second (gone).
  log.set_next_due(1, 0);
  CHECK(log.stalled_ns(200 * ms, 300 * ms) == 0);
  log.set_next_due(1, 200 * ms);
  CHECK(log.stalled_ns(1300 * ms, 1400 * ms) == 0);
  CHECK(log.stalled_ns(1100 * ms, 1150 * ms) == 50 * ms);
}

TEST_CASE("stall log: overlapping records count once") {
  TestStallLog test;
  quad::dds::StallLog& log = test.log;
  const int64_t ms = 1'000'000;
  // Partial credits of a slowed vCPU, then its starved episode's record over
  // all of them (slowdown_estimator.hpp), then the episode's next credit.
  log.record_lost(0, 10 * ms, 11 * ms);
  log.record_lost(0, 13 * ms, 14 * ms);
  log.record_lost(0, 9 * ms, 17 * ms);
  log.record_lost(0, 17 * ms, 18 * ms);
  CHECK(log.stalled_ns(0, 100 * ms) == 9 * ms);
  CHECK(log.stalled_ns(12 * ms, 100 * ms) == 6 * ms);
  CHECK(log.stalled_ns(10 * ms, 16 * ms) == 6 * ms);
  // A late wake-up's lead-in over a daemon pass logged just before it: 3 ms, not 4.
  log.record_lost(1, 40 * ms, 41 * ms);
  log.record(1, 41 * ms, 43 * ms);  // credited from 40 ms
  CHECK(log.stalled_ns(30 * ms, 50 * ms) == 3 * ms);
  // A 36 ms gap against a 3 ms deadline (excess 33 ms) inside a 34 ms
  // episode is machine; the same gap with only the partial credits is not.
  log.record_lost(0, 100 * ms, 134 * ms);
  CHECK(log.machine_caused(99 * ms, 135 * ms, 33 * ms));
  CHECK_FALSE(log.machine_caused(8 * ms, 44 * ms, 33 * ms));
}

TEST_CASE("security access table: every topic has a publisher and every named topic exists") {
  // deploy/security/access.table is the one source of the permissions
  // (make_certs.sh): a topic missing here would be denied to its writer at
  // start-up; a misspelt one would grant nothing.
  const std::vector<const TopicSpec*> all{&topics::kTrueState,        &topics::kImu,
                                          &topics::kMeasuredState,    &topics::kDisturbanceEstimate,
                                          &topics::kReference,        &topics::kAttitudeSetpoint,
                                          &topics::kActuatorCmd,      &topics::kActuatorCmdDiag,
                                          &topics::kAttitudeSetpointDiag, &topics::kControlSelect,
                                          &topics::kControlStatus,    &topics::kHealth,
                                          &topics::kMocap,            &topics::kEstimatorStatus};
  std::ifstream in(std::string(QUAD_SOURCE_DIR) + "/deploy/security/access.table");
  REQUIRE(in.good());
  SecurityGrant everyone;  // the union of every row
  std::string line;
  int rows = 0;
  auto split = [](const std::string& list, std::vector<std::string>* out) {
    if (list == "-") return;
    size_t from = 0;
    while (from <= list.size()) {
      const size_t comma = list.find(',', from);
      out->push_back(list.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
      if (comma == std::string::npos) break;
      from = comma + 1;
    }
  };
  while (std::getline(in, line)) {
    line = line.substr(0, line.find('#'));
    std::istringstream fields(line);
    std::string identity, pub, sub;
    if (!(fields >> identity)) continue;
    REQUIRE((fields >> pub >> sub));
    ++rows;
    split(pub, &everyone.publish);
    split(sub, &everyone.subscribe);
  }
  CHECK(rows >= 11);
  for (const TopicSpec* t : all) {
    INFO(t->name);
    CHECK(everyone.may_publish(t->name));
    CHECK(everyone.may_subscribe(t->name));
  }
  for (const auto& named : everyone.publish) {
    INFO(named);
    CHECK(std::any_of(all.begin(), all.end(), [&](const TopicSpec* t) { return fnmatch(named.c_str(), t->name, 0) == 0; }));
  }
  for (const auto& named : everyone.subscribe) {
    INFO(named);
    CHECK(std::any_of(all.begin(), all.end(), [&](const TopicSpec* t) { return fnmatch(named.c_str(), t->name, 0) == 0; }));
  }
}

// [fifo]: needs SCHED_FIFO; its own ctest entry, skipped with the reason where
// it is refused (tests/dds/fifo_cases.sh).
TEST_CASE("thread roles: a quiet start raises every other thread, not the ones excepted", "[fifo]") {
  // The rejoin of a restarted standby (docs/fault-tolerance.md#supervisor): its library's
  // threads start low and are raised once its inputs are live.
  std::atomic<pid_t> worker_tid{0};
  std::atomic<bool> done{false};
  std::thread worker([&] {
    worker_tid = static_cast<pid_t>(gettid());
    while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  while (worker_tid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const pid_t self = static_cast<pid_t>(gettid());
  const std::string w = set_other_threads_priority(1, {self});
  CHECK(w.empty());
  CHECK(sched_getscheduler(worker_tid) == SCHED_FIFO);
  CHECK(sched_getscheduler(self) == SCHED_OTHER);  // excepted: left alone
  CHECK(set_other_threads_priority(0, {self}).empty());
  CHECK(sched_getscheduler(worker_tid) == SCHED_OTHER);
  done = true;
  worker.join();
}

namespace {
// The calling thread's effective scheduling priority as the kernel uses it
// (/proc: field 18, -1 - rtprio for SCHED_FIFO; a priority-inheritance boost
// shows here, not in sched_getparam).
int effective_priority() {
  std::ifstream f("/proc/thread-self/stat");
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::istringstream rest(all.substr(all.rfind(')') + 2));
  std::string field;
  for (int i = 3; i <= 18 && rest >> field; ++i) {
  }
  return std::stoi(field);
}

// A FIFO 10 thread holds the mutex while a FIFO 50 one waits for it: the
// holder's effective priority while the waiter waits, and after it let go
// (0, 0 when SCHED_FIFO is not permitted here).
template <typename Mutex>
std::pair<int, int> holder_priority_with_waiter() {
  Mutex m;
  std::atomic<int> stage{0};
  std::atomic<bool> permitted{true};
  int during = 0, after = 0;
  auto fifo = [&](int prio) {
    sched_param sp{};
    sp.sched_priority = prio;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) permitted = false;
  };
  std::thread holder([&] {
    fifo(10);
    m.lock();
    stage = 1;
    while (stage.load() < 2) std::this_thread::yield();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the waiter blocks meanwhile
    during = effective_priority();
    m.unlock();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    after = effective_priority();
  });
  std::thread waiter([&] {
    fifo(50);
    while (stage.load() < 1) std::this_thread::yield();
    stage = 2;
    m.lock();
    m.unlock();
  });
  holder.join();
  waiter.join();
  if (!permitted) return {0, 0};
  return {during, after};
}
}  // namespace

TEST_CASE("PiMutex: a FIFO 10 holder runs at its FIFO 50 waiter's priority until it lets go, a plain mutex does not", "[fifo]") {
  const auto [pi_during, pi_after] = holder_priority_with_waiter<PiMutex>();
  REQUIRE(pi_during != 0);  // 0: SCHED_FIFO refused
  CHECK(pi_during == -51);  // boosted to the waiter's FIFO 50
  CHECK(pi_after == -11);   // back to its own FIFO 10
  const auto [plain_during, plain_after] = holder_priority_with_waiter<std::mutex>();
  CHECK(plain_during == -11);  // the inversion PiMutex prevents
  CHECK(plain_after == -11);
}

namespace {
// SO_SNDTIMEO as the socket holds it [us].
long send_timeout_us(int fd) {
  timeval tv{};
  socklen_t len = sizeof tv;
  if (getsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, &len) != 0) return -1;
  return tv.tv_sec * 1'000'000L + tv.tv_usec;
}
}  // namespace

TEST_CASE("send timeout shim: answers the kernel's EDOM without it, passes everything else, and Fast DDS goes through it") {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(fd >= 0);
  const timeval a_day{0, 86'400'000'000L};  // what Fast DDS 2.9.1 passes before each datagram here
  // The kernel itself refuses it, and leaves the socket as it was: the answer the shim must repeat.
  errno = 0;
  CHECK(syscall(SYS_setsockopt, fd, SOL_SOCKET, SO_SNDTIMEO, &a_day, sizeof a_day) == -1);
  CHECK(errno == EDOM);
  CHECK(send_timeout_us(fd) == 0);
  const uint64_t refused_before = send_timeouts_refused();
  errno = 0;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &a_day, sizeof a_day) == -1);
  CHECK(errno == EDOM);
  const timeval negative{0, -1};
  errno = 0;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &negative, sizeof negative) == -1);
  CHECK(errno == EDOM);
  CHECK(send_timeouts_refused() == refused_before + 2);
  CHECK(send_timeout_us(fd) == 0);
  // A valid timeout, a short optval and another option are the kernel's.
  const timeval fifth{0, 200'000};  // whole ticks at HZ 100, 250, 300 or 1000: kept exactly
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &fifth, sizeof fifth) == 0);
  CHECK(send_timeout_us(fd) == 200'000);
  errno = 0;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &a_day, 8) == -1);
  CHECK(errno == EINVAL);
  const int bytes = 65536;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes) == 0);
  CHECK(send_timeouts_refused() == refused_before + 2);
  CHECK(send_timeout_us(fd) == 200'000);
  close(fd);
  // The library's own calls land here (symbol interposition): its
  // discovery traffic is datagrams on UDP (two participants of one process
  // exchange user samples in-process, so those are not what is counted).
  const uint64_t library_before = send_timeouts_refused();
  Runtime pub_rt(config(12)), sub_rt(config(12));
  auto writer = pub_rt.make_writer<MeasuredState>(topics::kMeasuredState);
  auto reader = sub_rt.make_reader<MeasuredState>(topics::kMeasuredState);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0; }, 5000));
  INFO("refused while two participants met: " << send_timeouts_refused() - library_before);
  CHECK(send_timeouts_refused() - library_before >= 4);
  pub_rt.destroy(writer);
  sub_rt.destroy(reader);
}
