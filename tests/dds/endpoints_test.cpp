// The DDS runtime layer's endpoints against a real Fast DDS: discovery, the
// XML profile being the one loaded, exclusive topics, deadlines and our gap
// check, decimated and batched reception, bad input, the security table.
#include "dds_test_util.hpp"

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
