# Landing configuration with the dust contact law fitted by `lunar-dust calibrate`
# against lunar regolith simulant (paper) at sigma2 = 26 kPa with the physical membrane: kn = ks = 1.000e5 N/m,
# mu = 0.5, mu_r = 0.4 (misfit 1.7 kPa; -2.9 % at 4 % strain, +2.6 % at most
# over 6-10 %), on a specimen compacted with friction 0.5 (porosity 0.390 when
# shearing started). Everything else from config/paper_disc.yaml.
gravity_mps2: 1.68
dust:
  name: dust
  density_kg_per_m3: 2770.0
  normal_stiffness_n_per_m: 100000.0
  tangential_stiffness_n_per_m: 100000.0
  friction_coefficient: 0.5
  normal_damping_ratio: 0.7
  tangential_damping_ratio: 0.7
  rolling_friction_coefficient: 0.4
bed:
  width_lander_diameters: 2.0
  fine:
    r1_min_m: 0.004
    r1_max_m: 0.005
    depth_m: 0.015
    shapes:
    - angular
    - sub-angular
    - elongated
    - sub-rounded
  coarse:
    size_ratio: 3.0
    depth_m: 0.04
    shapes:
    - angular
    - sub-angular
    - elongated
    - sub-rounded
  seed: 1
  settle:
    kinetic_energy_ratio: 1.0e-6
    max_time_s: 3.0
  shapes_file: null
lander:
  disc_diameter_m: 0.15
  sphere_diameter_m: 0.02
  material:
    name: lander
    density_kg_per_m3: 25000.0
    normal_stiffness_n_per_m: 1000000.0
    tangential_stiffness_n_per_m: 1000000.0
    friction_coefficient: 0.7
    normal_damping_ratio: 0.7
    tangential_damping_ratio: 0.7
touchdown:
  speed_mps: 2.0
  angle_deg: 0.0
  azimuth_deg: 0.0
  attitude_wxyz:
  - 1.0
  - 0.0
  - 0.0
  - 0.0
  max_speed_mps: 6.0
  max_angle_deg: 60.0
  max_tilt_deg: 30.0
prediction:
  horizon_s: 1.5
  sample_interval_s: 0.002
  end_count: 2
  end_fraction: 0.05
  height_band_m: 0.01
  snapshot_times_s:
  - 0.05
  - 0.1
  - 0.2
  - 0.3
numerics:
  time_step_s: null
  skin_m: 0.002
  sleep:
    enabled: true
    sleep_speed_mps: 0.002
    sleep_after_s: 0.02
    wake_speed_mps: 0.02
    wake_overlap_fraction: 0.01
  threads: null
cache_dir: null
