// The vehicle-ground link model (components/common/link_model.hpp, docs/hosts-and-links.md#the-link-in-quadsim).
#include <catch2/catch.hpp>

#include "common/link_model.hpp"

#include <cmath>
#include <stdexcept>

using quad::LinkChannel;
using quad::LinkParams;
using quad::parse_netem;

TEST_CASE("netem syntax: delay, jitter and loss, bad input names what it could not read") {
  const LinkParams a = parse_netem("delay 5ms 1ms loss 1%");
  CHECK(a.delay_ms == 5.0);
  CHECK(a.jitter_ms == 1.0);
  CHECK(a.loss_percent == 1.0);
  const LinkParams b = parse_netem("loss 0.5% delay 2500us");
  CHECK(b.delay_ms == Approx(2.5));
  CHECK(b.jitter_ms == 0.0);
  CHECK(b.loss_percent == 0.5);
  CHECK(parse_netem("delay 0.01s").delay_ms == Approx(10.0));
  CHECK_FALSE(parse_netem("").active());
  CHECK_THROWS_WITH(parse_netem("delay 5"), Catch::Contains("'5'"));
  CHECK_THROWS_WITH(parse_netem("loss 1"), Catch::Contains("'1'"));
  CHECK_THROWS_WITH(parse_netem("loss 120%"), Catch::Contains("120%"));
  CHECK_THROWS_WITH(parse_netem("rate 1mbit"), Catch::Contains("'rate'"));
  CHECK_THROWS_AS(parse_netem("delay -3ms"), std::invalid_argument);
}

TEST_CASE("link: a fixed delay hands each sample on exactly that much later, in order") {
  LinkChannel<int> c;
  c.configure({5.0, 0.0, 0.0}, 16, 1);
  int got = -1, delivered = 0;
  for (int k = 0; k < 100; ++k) {
    const double t = k * 1e-3;
    c.send(t, k);
    if (c.receive(t + 1e-9, &got)) {
      CHECK(got == k - 5);  // sent 5 ticks ago
      ++delivered;
    }
  }
  CHECK(delivered == 95);
  CHECK(c.lost() == 0);
  CHECK(c.superseded() == 0);
}

TEST_CASE("link: loss drops the configured share, jitter reorders and a reader keeps only newer samples") {
  LinkChannel<int> lossy;
  lossy.configure({0.0, 0.0, 10.0}, 8, 7);
  int got = 0, delivered = 0;
  for (int k = 0; k < 20000; ++k) {
    lossy.send(k * 1e-3, k);
    delivered += lossy.receive(k * 1e-3, &got);
  }
  CHECK(lossy.lost() == static_cast<uint64_t>(20000 - delivered));
  CHECK(std::abs(lossy.lost() / 20000.0 - 0.10) < 0.01);

  LinkChannel<int> jittery;
  jittery.configure({5.0, 3.0, 0.0}, 32, 3);
  int last = -1;
  double max_delay = 0.0, min_delay = 1.0;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * 1e-3;
    jittery.send(t, k);
    if (jittery.receive(t, &got)) {
      CHECK(got > last);  // never an older sample after a newer one
      last = got;
      max_delay = std::max(max_delay, t - got * 1e-3);
      min_delay = std::min(min_delay, t - got * 1e-3);
    }
  }
  CHECK(max_delay <= 8e-3 + 1e-9);  // delay + jitter, rounded up to the receiving tick
  CHECK(min_delay >= 2e-3 - 1e-9);  // delay - jitter
  CHECK(jittery.superseded() > 0);  // with 3 ms of jitter at 1 kHz, samples overtake each other
  CHECK(jittery.lost() == 0);
}

TEST_CASE("link: a cut (100 % loss) delivers nothing, the same seed gives the same flight") {
  LinkChannel<int> cut;
  cut.configure({0.0, 0.0, 100.0}, 4, 1);
  int got = 0;
  for (int k = 0; k < 100; ++k) {
    cut.send(k * 1e-3, k);
    CHECK_FALSE(cut.receive(k * 1e-3, &got));
  }
  LinkChannel<int> a, b;
  a.configure({2.0, 1.5, 5.0}, 16, 42);
  b.configure({2.0, 1.5, 5.0}, 16, 42);
  for (int k = 0; k < 1000; ++k) {
    a.send(k * 1e-3, k);
    b.send(k * 1e-3, k);
    int x = -1, y = -1;
    CHECK(a.receive(k * 1e-3, &x) == b.receive(k * 1e-3, &y));
    CHECK(x == y);
  }
}

TEST_CASE("packet link: loss rate, delay within [delay - jitter, delay + jitter], never early, a cut drops all") {
  quad::PacketLink link(5);
  link.set_params({4.0, 1.5, 2.0});
  int64_t now = 1'000'000'000;
  uint64_t dropped = 0;
  double lo = 1e9, hi = -1e9, sum = 0.0;
  int passed = 0;
  for (int k = 0; k < 50000; ++k, now += 100'000) {
    const quad::PacketLink::Verdict v = link.decide(now);
    if (v.drop) { ++dropped; continue; }
    const double d_ms = (v.release_ns - now) * 1e-6;
    lo = std::min(lo, d_ms);
    hi = std::max(hi, d_ms);
    sum += d_ms;
    ++passed;
  }
  CHECK(link.seen() == 50000);
  CHECK(link.dropped() == dropped);
  CHECK(std::abs(dropped / 50000.0 - 0.02) < 0.003);
  CHECK(lo >= 2.5 - 1e-6);
  CHECK(hi <= 5.5 + 1e-6);
  CHECK(hi - lo > 2.9);                          // the jitter spreads over its whole range
  CHECK(std::abs(sum / passed - 4.0) < 0.02);   // centred on the delay
  quad::PacketLink early(1);
  early.set_params({0.5, 2.0, 0.0});  // jitter larger than the delay: clamped at "now"
  for (int k = 0; k < 1000; ++k) CHECK(early.decide(now).release_ns >= now);
  link.set_cut(true);
  for (int k = 0; k < 100; ++k) CHECK(link.decide(now).drop);
  link.set_cut(false);
  link.set_params({});
  const quad::PacketLink::Verdict v = link.decide(now);
  CHECK_FALSE(v.drop);
  CHECK(v.release_ns == now);
}
