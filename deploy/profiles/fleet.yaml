# A fleet of three (docs/fleet.md): they stand in a row on the ground, take
# off into a triangle (fleet.vehicles' offset_m) during the take-off, and fly
# the default figure8 in it. Everything else is default.yaml's.
scenario:
  name: figure8
fleet:
  min_separation_m: 1.0
  assemble_tolerance_m: 0.25
  vehicles:
    - {name: alpha, start_m: [0, -3], offset_m: [0, 0]}
    - {name: bravo, start_m: [3, -3], offset_m: [3, 0]}
    - {name: charlie, start_m: [6, -3], offset_m: [1.5, 2.6]}
