# A blown-bed atlas over the tiny test bed (tests/data/node_tiny.yaml) for the tests: the sample
# descents' lander and touchdown speeds, its descent at 1.9 m/s with the gas on the bed from
# 3 m, the engine cut at two nozzle altitudes: 2 speeds x 2 cut-offs x 2 bed seeds = 8 cases.
speed_mps: [0.9, 2.1]
angle_deg: [0]
cutoff_altitude_m: [0.8, 1.6]
plume_config: plume_change4_bed.yaml
bed_seeds: [1, 2]
tolerance: { tilt_deg: 1.0, angle_deg: 2.0 }
metadata:
  purpose: tests (the tiny bed is dominated by its walls; not for predictions)
