#!/usr/bin/env python3
"""Writes the benchmark's starting bed for LAMMPS.

Reads a settled bed (one `x y z` line per sphere centre, metres; `#` lines are comments;
gzip if the name ends in .gz), keeps the N lowest spheres (by z, as `lunar-dust bench` does)
and writes them as a LAMMPS data file for `atom_style sphere`: one atom type, each atom
`id type diameter density x y z`, in a box 0.1 m square from z = 0 to three radii above the
highest centre. No velocities and no contact history: both codes start from rest.

usage: subset.py BED N OUT.data
"""
import gzip
import sys

RADIUS_M = 1.0e-3        # sphere radius
DENSITY = 2770.0         # kg/m^3
BOX_M = 0.1              # side of the square floor; walls at 0 and BOX_M in x and y


def main(argv):
    if len(argv) != 4:
        sys.exit(__doc__.strip().splitlines()[-1])
    bed, n, out = argv[1], int(argv[2]), argv[3]
    opener = gzip.open if bed.endswith(".gz") else open
    with opener(bed, "rt") as f:
        centres = [tuple(float(v) for v in line.split()[:3])
                   for line in f if line.strip() and not line.startswith("#")]
    if not 0 < n <= len(centres):
        sys.exit(f"N must be 1..{len(centres)} (the bed's spheres), not {n}")
    centres.sort(key=lambda c: c[2])
    centres = centres[:n]
    z_top = max(c[2] for c in centres) + 3 * RADIUS_M
    with open(out, "w") as f:
        f.write(f"bottom {n} spheres of {bed}\n\n{n} atoms\n1 atom types\n\n")
        f.write(f"0 {BOX_M} xlo xhi\n0 {BOX_M} ylo yhi\n0 {z_top:.6f} zlo zhi\n\n")
        f.write("Atoms # sphere\n\n")
        for i, (x, y, z) in enumerate(centres, start=1):
            f.write(f"{i} 1 {2 * RADIUS_M} {DENSITY} {x!r} {y!r} {z!r}\n")


if __name__ == "__main__":
    main(sys.argv)
