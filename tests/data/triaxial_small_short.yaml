# The reduced triaxial specimen of triaxial_small.yaml, sheared to 1.5 % only: a calibration
# grid whose points take seconds (tests/calibrate_slurm.rs).
specimen:
  r1_min_m: 0.0025
  r1_max_m: 0.00375
membrane:
  sphere_radius_m: 0.002
  layers: 25
loading:
  max_axial_strain: 0.015
