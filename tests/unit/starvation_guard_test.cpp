#include <catch2/catch.hpp>

#include "../../components/common/starvation_guard.hpp"

using quad::StarvationGuard;
using Change = StarvationGuard::Change;

TEST_CASE("starvation guard: lowers after the set run of releases without input and raises after the recovery run") {
  StarvationGuard g(2, 3);
  CHECK(g.step(true) == Change::kNone);
  CHECK(g.step(false) == Change::kNone);  // one missed release: a late hop, not starvation
  CHECK(g.step(true) == Change::kNone);   // the run of misses restarts
  CHECK(g.step(false) == Change::kNone);
  CHECK(g.step(false) == Change::kLower);
  CHECK(g.lowered());
  CHECK(g.step(false) == Change::kNone);  // stays lowered, one change only
  CHECK(g.step(true) == Change::kNone);
  CHECK(g.step(true) == Change::kNone);
  CHECK(g.step(false) == Change::kNone);  // the recovery run restarts
  CHECK(g.lowered());
  CHECK(g.step(true) == Change::kNone);
  CHECK(g.step(true) == Change::kNone);
  CHECK(g.step(true) == Change::kRaise);
  CHECK_FALSE(g.lowered());
  CHECK(g.lowerings() == 1);
  CHECK(g.step(false) == Change::kNone);
  CHECK(g.step(false) == Change::kLower);
  CHECK(g.lowerings() == 2);
}

TEST_CASE("starvation guard: off when after_releases is 0 and a recovery run is at least one release") {
  StarvationGuard off(0, 10);
  for (int i = 0; i < 100; ++i) CHECK(off.step(false) == Change::kNone);
  CHECK(off.lowerings() == 0);
  StarvationGuard one(1, 0);
  CHECK(one.step(false) == Change::kLower);
  CHECK(one.step(true) == Change::kRaise);
}
