# Smoke test: take off to (0,0,5) and hold, no disturbance.
scenario:
  name: hover
  duration_s: 20
  window_s: [10, 20]
runtime:
  # CPU placement (docs/realtime.md#scheduling): the 1 kHz chain (plant, sensors,
  # observer, attitude) on the last CPU, so each hand-over inside it is a
  # same-CPU wake-up; the position controller, the trajectory and the recorder
  # on CPU 0, so the chain's CPU keeps headroom. Measured: every topic's p99
  # under 0.7 ms with a busy loop on each core; all on one CPU saturated it.
  cpus: last
placement:
  position: "0"
  trajectory: "0"
  recorder: "0"
  # Hot standbys (--standby) on CPU 0 too: beside the active chain they pushed
  # its CPU into saturation (docs/realtime.md#scheduling: e2e p99 halved, software
  # deadline misses ~25x fewer in 30 s standby figure8s).
  standby: "0"
