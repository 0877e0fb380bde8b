#!/usr/bin/env bash
# tools/sweep.py on a real Dask cluster on 127.0.0.1 (a scheduler and two
# workers this test starts and stops): the merged sweep.csv and
# sweep_points.csv are the bytes of the same sweep run by one quadsim; with
# a worker killed half-way the sweep still completes, every row once.
# Skipped (77) without Debian's python3-distributed.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
py=/usr/bin/python3
if ! "$py" -c "import distributed" 2>/dev/null || [ ! -x /usr/bin/dask ]; then
  echo "SKIP: no python3-distributed (tools/setup.sh installs it)"; exit 77
fi
source "$root/tools/dask_local.sh"
cleanup() { local rc=$?; dask_local_stop; rm -rf "$work"; exit $rc; }
trap cleanup EXIT
fail() { echo "FAIL: $*"; tail -5 "$work"/*.log 2>/dev/null; exit 1; }
cd "$work"
dask_local_start "$work" 2 || fail "the workers did not register"
w1=${DASK_PIDS[1]}
opts=(--scenario figure8 --duration 14 --sweep gains.attitude.tau1=300:700:4 --sweep link.delay_ms=0,2 --seeds 1..2)
"$bin" "${opts[@]}" --out local > /dev/null 2>&1 || fail "the local sweep: exit $?"
"$py" "$root/tools/sweep.py" --scheduler "$DASK_SCHEDULER" --quadsim "$bin" --shard-points 2 --out dask -- "${opts[@]}" \
  > sweep.log 2>&1 || fail "sweep.py: exit $? ($(tail -3 sweep.log))"
cmp local/sweep.csv dask/sweep.csv || fail "sweep.csv on Dask differs from the local run"
cmp local/sweep_points.csv dask/sweep_points.csv || fail "sweep_points.csv on Dask differs from the local run"
echo "ok   8 points x 2 seeds in 4 shards on two workers: sweep.csv and sweep_points.csv the local run's bytes"
# A worker killed while the shards run: its shard goes to the other one.
long=(--scenario figure8 --duration 50 --sweep gains.attitude.tau1=300:700:12 --seeds 1..16)  # ~1 s a shard
"$bin" "${long[@]}" --out local_long > /dev/null 2>&1 || fail "the local long sweep: exit $?"
"$py" "$root/tools/sweep.py" --scheduler "$DASK_SCHEDULER" --quadsim "$bin" --shard-points 1 --out dask_long -- "${long[@]}" \
  > sweep_long.log 2>&1 &
sweep=$!
for _ in $(seq 1 300); do grep -q "1 of 12 shards done" sweep_long.log 2>/dev/null && break; sleep 0.1; done
grep -q "shards done" sweep_long.log || fail "no shard finished before the kill ($(tail -2 sweep_long.log))"
before_kill=$(grep -c "shards done" sweep_long.log)
{ kill -9 "$w1"; wait "$w1"; } 2>/dev/null
[ "$before_kill" -lt 11 ] || fail "the sweep was nearly done before the kill ($before_kill of 12 shards): no test of a lost worker"
wait "$sweep"; rc=$?
[ "$rc" = 0 ] || fail "sweep.py after a worker was killed: exit $rc ($(tail -3 sweep_long.log))"
cmp local_long/sweep.csv dask_long/sweep.csv || fail "with a worker killed, sweep.csv differs from the local run"
rows=$(tail -n +2 dask_long/sweep.csv | cut -d, -f1,3 | sort | uniq -d | wc -l)
[ "$rows" = 0 ] || fail "rows twice in the merged sweep.csv"
echo "ok   a worker killed with $before_kill of 12 shards done: all 12 done on the other, every row once, the local run's bytes"
