# The Chang'e-4-like lander of config/plume_change4.yaml (its values, without their sources),
# with the gas on the DEM bed from a nozzle altitude of 3 m: the blown-bed atlas and node tests.
gravity_mps2: 1.62
lander:
  name: Chang'e-4 lander (7 500 N variable-thrust engine)
  mass_kg: 1200
  max_thrust_n: 7500
  reference_above_footpads_m: 0.6
  engines:
    - position_m: [0, 0, 0]
      axis: [0, 0, -1]
      thrust_share: 1.0
      exit_radius_m: 0.30
      exit_mach: 4.36
      gamma: 1.2
      molar_mass_kg_per_mol: 0.0206
      stagnation_temperature_k: 2590
      viscosity_reference_pa_s: 8.84e-5
      viscosity_reference_temperature_k: 3000
      viscosity_exponent: 0.78
descent:
  start_altitude_m: 20
  descent_speed_mps: 1.9
  cutoff_altitude_m: 0.6
  step_s: 0.1
  depth_band_m: [1.12, 2.0]
ejecta:
  launch_sites: 12
  launch_heights: 8
  capture_radius_m: 100
bed:
  start_altitude_m: 3.0
