# Grain templates: rigid clumps of spheres (Lu et al. 2011; docs/method.md#clump-shapes).
# Each template is a base sphere O (listed first) overlapped by corner spheres B_i.
# Units are free: the engine rescales every template so that its circumscribed radius about
# the base sphere's centre, max |c_i - c_0| + r_i, equals 1, then scales it by the grain's R1.
# Mass, centre and inertia are integrated over the union of the spheres (overlaps counted once).
# Add a shape by appending an entry; scenarios pick shapes by name.
shapes:
  - name: angular
    description: base sphere with four small corner spheres in tetrahedral directions (sharp corners)
    spheres:
      - { center: [0.0, 0.0, 0.0], radius: 0.55 }
      - { center: [0.35796, 0.35796, 0.35796], radius: 0.38 }
      - { center: [0.35796, -0.35796, -0.35796], radius: 0.38 }
      - { center: [-0.35796, 0.35796, -0.35796], radius: 0.38 }
      - { center: [-0.35796, -0.35796, 0.35796], radius: 0.38 }
  - name: sub-angular
    description: base sphere with three corner spheres in a plane at 120 degrees (blunt flat triangle)
    spheres:
      - { center: [0.0, 0.0, 0.0], radius: 0.62 }
      - { center: [0.52, 0.0, 0.0], radius: 0.48 }
      - { center: [-0.26, 0.45033, 0.0], radius: 0.48 }
      - { center: [-0.26, -0.45033, 0.0], radius: 0.48 }
  - name: elongated
    description: three equal spheres in a row, aspect ratio 2:1
    spheres:
      - { center: [0.0, 0.0, 0.0], radius: 0.5 }
      - { center: [0.5, 0.0, 0.0], radius: 0.5 }
      - { center: [-0.5, 0.0, 0.0], radius: 0.5 }
  - name: sub-rounded
    description: large base sphere with two shallow bumps (nearly round, asymmetric)
    spheres:
      - { center: [0.0, 0.0, 0.0], radius: 0.8 }
      - { center: [0.35, 0.0, 0.0], radius: 0.65 }
      - { center: [-0.17678, 0.28284, 0.10607], radius: 0.65 }
