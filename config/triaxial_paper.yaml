# The paper's triaxial test (Lu et al. 2011; docs/method.md#triaxial-test): the lab
# specimen, 39 mm x 80 mm, of the four clump shapes with R1 1-2.5 mm at 2770 kg/m^3, inside
# a membrane of 1 mm spheres in 79 rings, confined at 26 kPa and sheared to 10 % axial strain.
# The grains are compacted with friction 0.15 in a rigid mould (porosity 0.372 there); under
# the membrane at 26 kPa the porosity on the membrane's enclosed volume is then 0.352-0.353
# when shearing starts (measured), the paper's 0.35. (The default compaction friction, 0.1,
# does that for the coarser grains of the reduced test specimen; these finer grains pack
# denser: 0.338 with 0.1, 0.362 with 0.2, 0.373 with 0.3.) They fit the lab curve, which
# hardens, at 0.39 (friction 0.5, `calibrate --compaction-friction 0.5`): at 0.35 they soften.
# Every other key is shown with its default; a file need only name what it changes.
gravity_mps2: 9.81
specimen:
  diameter_m: 0.039
  height_m: 0.080
  target_porosity: 0.37       # in the mould (see the header)
  r1_min_m: 0.001
  r1_max_m: 0.0025
  shapes: [angular, sub-angular, elongated, sub-rounded]
  seed: 1
grains:                      # the contact law being calibrated (kn = ks, mu, mu_r)
  density_kg_per_m3: 2770
  normal_stiffness_n_per_m: 1.0e5
  tangential_stiffness_n_per_m: 1.0e5
  friction_coefficient: 0.3
  rolling_friction_coefficient: 0.0   # mu_r (0: no rolling resistance)
  rolling_damping_ratio: 0.0
  normal_damping_ratio: 0.7
  tangential_damping_ratio: 0.7
membrane:
  sphere_radius_m: 0.001
  layers: 79
  middle_spacing: 0.6        # centre spacing in the middle ring, sphere diameters
  end_spacing: 0.75          # ... in the end rings (fewer spheres)
  model: physical             # the lab's latex membrane; stiff: a bonded boundary of the paper's kind
  tensile_stiffness_n_per_m: 420   # E*t of latex: 1.4 MPa (ASTM D4767) x 0.3 mm
  stiff_bond_stiffness_n_per_m: 1.0e4  # the stiff model's bonds (E*t about 10 kN/m)
  bond_damping_ratio: 0.7
  material:
    density_kg_per_m3: 2770
    normal_stiffness_n_per_m: 1.0e5
    tangential_stiffness_n_per_m: 1.0e5
    friction_coefficient: 0.0
    normal_damping_ratio: 0.7
    tangential_damping_ratio: 0.7
platen:                      # rigid platens and the mould; mu 1: the grains meet them with
  density_kg_per_m3: 2770    # their own mu (the smaller one wins), rough ends as in the lab
  normal_stiffness_n_per_m: 1.0e5
  tangential_stiffness_n_per_m: 1.0e5
  friction_coefficient: 1.0
  normal_damping_ratio: 0.7
  tangential_damping_ratio: 0.7
preparation:
  compaction_friction: 0.15  # default 0.1 (see the header); 0 gives the densest packing
  compaction_speed_mps: 0.2
  rest_strain_rate_per_s: 0.1  # at rest: rms speed below this x the height (m/s)
  stress_tolerance: 0.02
  max_phase_time_s: 2.0
loading:
  confining_kpa: 26
  axial_strain_rate_per_s: 1.0   # inertial number ~1e-3 at this grain size
  max_axial_strain: 0.10
  sample_strain: 0.0025
  update_every_steps: 20
lab_curve:
  name: lunar regolith simulant (paper)
  points: [[0.04, 97.0], [0.05, 100.0], [0.075, 100.0], [0.10, 100.0]]
threads: 0
