# Smoke test: take off to (0,0,5) and hold, no disturbance.
scenario:
  name: hover
  duration_s: 20
  window_s: [10, 20]
