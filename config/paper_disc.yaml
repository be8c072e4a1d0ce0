# The paper's base case (Lu et al. 2011; docs/method.md#lander-disc): a 0.15 m disc of
# 0.02 m spheres (25 000 kg/m^3, 1e6 N/m, friction 0.7) landing at 2 m/s vertically on a
# two-layer bed of dust clumps (1e5 N/m, friction 0.3, 2770 kg/m^3, damping ratio 0.7) under
# the paper's gravity, 1.68 m/s^2. Every key not given here takes its default (see
# src/config/mod.rs).
#
# The paper does not give its grain sizes or bed extent. Here: fine grains of R1 4-5 mm
# (about 1 cm across), 1.5 cm of them over 4 cm of grains three times larger, in a trough two
# disc diameters wide: about 5 000 clumps, so that the bed settles in minutes and a
# prediction runs in a few minutes on two cores. Finer grains and a wider trough are one
# edit away (bed.fine.r1_*, bed.width_lander_diameters) at a cost that grows with the grain
# count and, through the time step, with the inverse 1.5th power of the grain size.
gravity_mps2: 1.68
dust:
  density_kg_per_m3: 2770
  normal_stiffness_n_per_m: 1.0e5
  tangential_stiffness_n_per_m: 1.0e5
  friction_coefficient: 0.3
  normal_damping_ratio: 0.7
  tangential_damping_ratio: 0.7
bed:
  width_lander_diameters: 2.0
  fine:
    r1_min_m: 4.0e-3
    r1_max_m: 5.0e-3
    depth_m: 0.015
    shapes: [angular, sub-angular, elongated, sub-rounded]
  coarse:
    size_ratio: 3.0
    depth_m: 0.04
  seed: 1
lander:
  disc_diameter_m: 0.15
  sphere_diameter_m: 0.02
  material:
    density_kg_per_m3: 25000
    normal_stiffness_n_per_m: 1.0e6
    tangential_stiffness_n_per_m: 1.0e6
    friction_coefficient: 0.7
    normal_damping_ratio: 0.7
    tangential_damping_ratio: 0.7
touchdown:
  speed_mps: 2.0
  angle_deg: 0.0
  azimuth_deg: 0.0
numerics:
  skin_m: 2.0e-3
prediction:
  horizon_s: 1.5
  sample_interval_s: 0.002
  height_band_m: 0.01
  snapshot_times_s: [0.05, 0.1, 0.2, 0.3]
