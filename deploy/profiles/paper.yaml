# The paper's ideal case: laws as printed (with ERRATA), perfect sensing.
scenario:
  name: figure8
controller:
  form: paper
  observer: true
observer:
  output_lpf_hz: 0
sensors:
  noise: false
runtime:
  # CPU affinity (README, "CPU affinity"): every thread of every process on the
  # last CPU. Measured: ~30 % less CPU and 4-10x fewer deadline misses than the
  # scheduler's choice (`none`), at a somewhat longer e2e latency tail.
  cpus: last
