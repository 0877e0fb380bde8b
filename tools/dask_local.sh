# A Dask scheduler and N workers on 127.0.0.1 for tests and benchmarks.
# Sourced: dask_local_start DIR N starts them (logs in DIR) and waits until
# every worker has registered; dask_local_stop stops the workers, then the
# scheduler, each within 5 s (safe under set -e: one already gone does not
# stop it). Sets DASK_PORT, DASK_SCHEDULER and DASK_PIDS.
DASK_PIDS=()
dask_local_start() {
  local dir="$1" n="$2" i
  DASK_PORT=$(( 20000 + ($$ % 20000) ))
  DASK_SCHEDULER="tcp://127.0.0.1:$DASK_PORT"
  /usr/bin/dask scheduler --host 127.0.0.1 --port "$DASK_PORT" --no-dashboard > "$dir/scheduler.log" 2>&1 &
  DASK_PIDS+=($!)
  for i in $(seq 1 "$n"); do
    /usr/bin/dask worker "$DASK_SCHEDULER" --nthreads 1 --no-nanny --no-dashboard --local-directory "$dir" \
      --name "w$i" > "$dir/worker$i.log" 2>&1 &
    DASK_PIDS+=($!)
  done
  for _ in $(seq 1 150); do
    [ "$(grep -l "Registered to" "$dir"/worker*.log 2>/dev/null | wc -l)" -ge "$n" ] && return 0
    sleep 0.2
  done
  return 1
}
dask_local_stop() {
  local p i
  for p in $(printf '%s\n' "${DASK_PIDS[@]}" | tac); do
    kill "$p" 2>/dev/null || true
    for i in $(seq 1 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  DASK_PIDS=()
}
