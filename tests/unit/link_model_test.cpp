// The vehicle-ground link model (components/common/link_model.hpp, README "Links").
#include <catch2/catch.hpp>

#include "common/link_model.hpp"

#include <cmath>
#include <stdexcept>

using quad::LinkChannel;
using quad::LinkParams;
using quad::parse_netem;

TEST_CASE("netem syntax: delay, jitter and loss; bad input names what it could not read") {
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

TEST_CASE("link: loss drops the configured share; jitter reorders and a reader keeps only newer samples") {
  LinkChannel<int> lossy;
  lossy.configure({0.0, 0.0, 10.0}, 8, 7);
  int got = 0, delivered = 0;
  for (int k = 0; k < 20000; ++k) {
    lossy.send(k * 1e-3, k);
    delivered += lossy.receive(k * 1e-3, &got);
  }
  CHECK(lossy.lost() == 20000 - delivered);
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

TEST_CASE("link: a cut (100 % loss) delivers nothing; the same seed gives the same flight") {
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
