# A small atlas over the tiny test bed (tests/data/node_tiny.yaml: 266 grains, a prediction
# in about two seconds) for the atlas tests: 3 speeds x 2 angles x 3 bed seeds = 18 cases.
speed_mps: [1.5, 2.0, 2.5]
angle_deg: [0, 15]
bed_seeds: [1, 2, 3]
tolerance: { tilt_deg: 1.0 }
metadata:
  purpose: tests (the tiny bed is dominated by its walls; not for predictions)
