# Chang'e-4's variable-thrust engine near touchdown, for the plume library
# (`lunar_dust::plume::config`). Every value has its source; "derived" means computed here from sourced
# values; "assumed" marks what no public source gives (docs/plume.md, "Configurations").
gravity_mps2: 1.62            # lunar surface gravity
lander:
  name: Chang'e-4 lander (7 500 N variable-thrust engine)
  # Landing mass about 1 200 kg (Chang'e-3's lander, NASA NSSDC; Chang'e-4's is of the same
  # design): lunar weight 1.94 kN, the thrust near touchdown.
  mass_kg: 1200
  # Thrust continuously variable from 1 500 to 7 500 N (SASTIND, 2013).
  max_thrust_n: 7500
  # The nozzle exit at touchdown: You et al. (2021) measured ejecta with the nozzle at about
  # 0.6 m, so its exit is at most that high above the footpads' soles; 0.6 m is used.
  reference_above_footpads_m: 0.6
  engines:
    - position_m: [0, 0, 0]
      axis: [0, 0, -1]
      thrust_share: 1.0
      # A 60 cm exit is reported in secondary sources only (assumed).
      exit_radius_m: 0.30
      # Area ratio, chamber state and exhaust of this storable-propellant engine are not
      # public: the Apollo descent engine's values are used (assumed), exit Mach 4.36,
      # gamma 1.2, 20.6 g/mol, 2 590 K.
      exit_mach: 4.36
      gamma: 1.2
      molar_mass_kg_per_mol: 0.0206
      stagnation_temperature_k: 2590
      viscosity_reference_pa_s: 8.84e-5
      viscosity_reference_temperature_k: 3000
      viscosity_exponent: 0.78
descent:
  # Dust first seen 7 s before touchdown at 13 m (You et al. 2021): a mean 1.9 m/s over that
  # stretch (derived). The integration starts above the onset of erosion.
  start_altitude_m: 20
  descent_speed_mps: 1.9
  # You et al. measured ejecta with the nozzle at about 0.6 m: the engine still fired there.
  cutoff_altitude_m: 0.6
  step_s: 0.1
  # The observed mean erosion depth, 0.7 cm, is between 1.12 m and 2 m from the centreline.
  depth_band_m: [1.12, 2.0]

# How the ejecta are followed: numerics, not physics (docs/plume.md, "The wall jet and the
# ejecta"). Parcels launch from this many bands of equal eroded mass per sector, each at this
# many heights through the wall jet's boundary layer; the cloud is counted within the radius.
ejecta:
  launch_sites: 12
  launch_heights: 8
  capture_radius_m: 100
