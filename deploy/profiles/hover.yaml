# Smoke test: take off to (0,0,5) and hold, no disturbance.
scenario:
  name: hover
  duration_s: 20
  window_s: [10, 20]
runtime:
  # CPU affinity (README, "CPU affinity"): every thread of every process on the
  # last CPU. Measured: ~30 % less CPU and 4-10x fewer deadline misses than the
  # scheduler's choice (`none`), at a somewhat longer e2e latency tail.
  cpus: last
