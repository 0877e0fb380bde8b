# Default profile: the paper's scenario 2 (figure8) with DO-STNTSMC, practical
# form, realistic sensor noise. Every key not given here keeps its default from
# components/common/params.hpp (Table 1, Table 2 + ERRATA #15); print the full
# profile with `quadsim --dump-profile` and list keys with `--help-keys`.
scenario:
  name: figure8
  duration_s: 50
  window_s: [10, 50]
controller:
  attitude: stntsmc
  position: stntsmc
  form: practical
  observer: true
sensors:
  noise: true
rates:
  plant_hz: 1000
  attitude_hz: 1000
  position_hz: 200
  trajectory_hz: 100
seed: 1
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
