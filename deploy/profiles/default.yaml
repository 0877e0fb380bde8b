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
  # CPU affinity (README, "CPU affinity"): every thread of every process on the
  # last CPU. Measured: ~30 % less CPU and 4-10x fewer deadline misses than the
  # scheduler's choice (`none`), at a somewhat longer e2e latency tail.
  cpus: last
