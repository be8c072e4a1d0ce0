# A reduced triaxial specimen for the test suite: the lab cylinder (39 mm x 80 mm) with fewer,
# larger grains (R1 2.5-3.75 mm, about 1070 of them) and a coarser membrane (2 mm spheres,
# 25 rings); everything else as config/triaxial_paper.yaml (the defaults).
specimen:
  r1_min_m: 0.0025
  r1_max_m: 0.00375
membrane:
  sphere_radius_m: 0.002
  layers: 25
