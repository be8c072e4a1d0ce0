# A reduced bed for the test suite: the paper's physics (disc, dust, two layers, g = 1.68) on a
# narrower trough of larger grains, so that a prediction takes seconds. Its settled bed is
# cached in tests/data/beds/ (committed), keyed like any other.
gravity_mps2: 1.68
bed:
  width_lander_diameters: 1.5
  fine: { r1_min_m: 5.0e-3, r1_max_m: 6.0e-3, depth_m: 0.012 }
  coarse: { size_ratio: 3.0, depth_m: 0.06 }
  seed: 7
numerics:
  skin_m: 2.0e-3
prediction:
  horizon_s: 1.0
  sample_interval_s: 0.004
  height_band_m: 0.01
  snapshot_times_s: [0.05, 0.1, 0.2]
cache_dir: beds
