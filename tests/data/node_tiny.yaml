# A tiny landing (a few hundred large grains, 0.3 s horizon) for the ROS 2 node tests: a
# prediction takes seconds. Its settled bed is cached (committed) in tests/data/beds/.
gravity_mps2: 1.68
bed:
  width_lander_diameters: 1.2
  fine: { r1_min_m: 8.0e-3, r1_max_m: 9.0e-3, depth_m: 0.012 }
  coarse: { size_ratio: 2.0, depth_m: 0.03 }
prediction:
  horizon_s: 0.3
  sample_interval_s: 0.01
  snapshot_times_s: [0.05, 0.1]
cache_dir: beds
