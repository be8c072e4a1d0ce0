# The Apollo lunar module's descent engine near touchdown (Apollo 11 to 14), for the
# plume library (`lunar_dust::plume::config`). Every value has its source; "derived" means
# computed here from sourced values (docs/plume.md, "Configurations").
gravity_mps2: 1.62            # lunar surface gravity
lander:
  name: Apollo lunar module (descent stage engine, DPS)
  # About 7 300 kg at touchdown (ascent stage, dry descent stage and residual propellant; an
  # estimate): its lunar weight, 11.8 kN, is the thrust near touchdown.
  mass_kg: 7300
  # DPS maximum thrust 10 125 lbf (45.0 kN), throttleable 10-60 % (the engine's published
  # data; other sources give 9 870-10 500 lbf).
  max_thrust_n: 45040
  # Height of the nozzle exit above the footpads' soles: about 1 m (the minimum nozzle height
  # of the LPI_Solver lunar plume model; no primary figure found).
  reference_above_footpads_m: 1.0
  engines:
    - position_m: [0, 0, 0]       # the plume reference point is the centre of the exit
      axis: [0, 0, -1]
      thrust_share: 1.0
      # Engine (nozzle) diameter 59.0 in = 1.50 m (Apollo 14 and earlier), taken as the exit's.
      exit_radius_m: 0.75
      # Exit area ratio 47.5 (Apollo 14 and earlier) with gamma 1.2: exit Mach 4.360 (derived,
      # isentropic area-Mach relation).
      exit_mach: 4.36
      # Ratio of specific heats and molar mass of Aerozine 50 / N2O4 exhaust (H2O, N2, H2, CO,
      # CO2 of Fontes, Mantovani & Metzger 2022, as used by LPI_Solver): 1.2 and 20.6 g/mol.
      gamma: 1.2
      molar_mass_kg_per_mol: 0.0206
      # Chamber temperature that gives this nozzle a vacuum specific impulse of 305 s (the DPS:
      # 311 s at full thrust, 285 s at 10 %), through F/mdot = u_e (1 + 1/(gamma Me^2)):
      # 2 590 K (derived).
      stagnation_temperature_k: 2590
      # Viscosity of the exhaust, mu = 1.71575e-7 T^0.78 Pa s (LPI_Solver's law): 8.84e-5 Pa s
      # at 3 000 K.
      viscosity_reference_pa_s: 8.84e-5
      viscosity_reference_temperature_k: 3000
      viscosity_exponent: 0.78
# The soil takes its defaults (Carrier 2003 sizes; Lunar Sourcebook densities; Metzger 2024
# erosion constants): docs/plume.md, "The soil" and "Erosion".
descent:
  # The integration starts above the onset of erosion (about 32 m here), at the final
  # descent rate of Apollo 11, 2.5 ft/s (0.8 m/s; dust first reported at 40 ft, 12 m).
  start_altitude_m: 40
  descent_speed_mps: 0.8
  # Contact light at a probe altitude of about 5 ft (1.5 m): the footpads at 1.5 m and the
  # nozzle exit 1 m above them, 2.5 m (derived); the engine was shut down about 1 s later.
  cutoff_altitude_m: 2.5
  step_s: 0.1

# How the ejecta are followed: numerics, not physics (docs/plume.md, "The wall jet and the
# ejecta"). Parcels launch from this many bands of equal eroded mass per sector, each at this
# many heights through the wall jet's boundary layer; the cloud is counted within the radius.
ejecta:
  launch_sites: 12
  launch_heights: 8
  capture_radius_m: 100
