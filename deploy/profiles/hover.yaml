# Smoke test: take off to (0,0,5) and hold, no disturbance.
scenario:
  name: hover
  duration_s: 20
  window_s: [10, 20]
runtime:
  # CPU affinity (README, "CPU affinity"): `last` puts every process on one CPU
  # (less CPU, fewer deadline misses, but a longer e2e latency tail; figure8
  # diverged once that way in a fresh-clone test), so the default leaves the
  # scheduler's choice.
  cpus: none
