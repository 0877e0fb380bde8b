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
