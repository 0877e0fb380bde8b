# Smoke test: take off to (0,0,5) and hold, no disturbance.
scenario:
  name: hover
  duration_s: 20
  window_s: [10, 20]
runtime:
  # Every process of the stack on one CPU (the last one): process-to-process
  # hand-overs become same-CPU wake-ups (README, "CPU affinity").
  cpus: last
