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
  # CPU affinity (README, "CPU affinity"): `last` puts every process on one CPU
  # (less CPU, fewer deadline misses, but a longer e2e latency tail; figure8
  # diverged once that way in a fresh-clone test), so the default leaves the
  # scheduler's choice.
  cpus: none
