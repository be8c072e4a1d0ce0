#!/usr/bin/env python3
"""Bed-extent convergence of the landing prediction.

Runs `lunar-dust predict` (the base touchdown, 2 m/s vertical) on variants of a landing
configuration whose trough is wider, or whose coarse layer is deeper, by factors of 4/3, each on
several bed seeds, two runs at a time on one thread each, and prints a table of the outputs
(mean and standard deviation over the seeds) with the change from one extent to the next.

    python3 scripts/bed_convergence.py --bin target/release/lunar-dust \
        --config config/paper_disc.yaml --widths 2,2.667,3.556 --seeds 1,2,3 --out conv

Results already in OUT (one JSON per run) are reused, so an interrupted study resumes. The
beds are cached in OUT/beds. docs/atlas.md ("Bed extent") holds the table this produced.
"""
import argparse
import concurrent.futures as cf
import json
import os
import statistics
import subprocess
import sys

import yaml

KEYS = [
    ("peak_levitated_count", "peak count", 1),
    ("cloud_top_at_peak_m", "cloud top at peak, mm", 1e3),
    ("scale_height_m", "H, mm", 1e3),
    ("max_height_m", "highest grain, mm", 1e3),
    ("flight_time_s", "flight, s", 1),
    ("lander_penetration_m", "disc sank, mm", 1e3),
]


def variant(base, width, coarse_depth, seed, out):
    cfg = dict(base)
    bed = dict(cfg.get("bed", {}))
    bed["width_lander_diameters"] = width
    coarse = dict(bed.get("coarse", {}))
    if coarse_depth is not None:
        coarse["depth_m"] = coarse_depth
    bed["coarse"] = coarse
    bed["seed"] = seed
    cfg["bed"] = bed
    numerics = dict(cfg.get("numerics", {}))
    numerics["threads"] = 1
    cfg["numerics"] = numerics
    cfg["cache_dir"] = os.path.abspath(os.path.join(out, "beds"))
    return cfg


def run(binary, cfg, name, out):
    result = os.path.join(out, name + ".json")
    if os.path.exists(result):
        with open(result) as f:
            return name, json.load(f)
    path = os.path.join(out, name + ".yaml")
    with open(path, "w") as f:
        yaml.safe_dump(cfg, f)
    p = subprocess.run([binary, "predict", "--config", path, "--json"],
                       capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"{name}: {p.stderr.strip()}")
    with open(result + ".tmp", "w") as f:
        f.write(p.stdout)
    os.replace(result + ".tmp", result)
    return name, json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="target/release/lunar-dust")
    ap.add_argument("--config", default="config/paper_disc.yaml")
    ap.add_argument("--widths", default="2,2.667,3.556")
    ap.add_argument("--coarse-depths", default="", help="coarse depths (m) at the first width")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="conv")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    with open(a.config) as f:
        base = yaml.safe_load(f)
    seeds = [int(s) for s in a.seeds.split(",")]
    widths = [float(w) for w in a.widths.split(",")]
    depths = [float(d) for d in a.coarse_depths.split(",") if d]
    groups = [(f"width {w:g} D", w, None) for w in widths]
    groups += [(f"width {widths[0]:g} D, coarse {1e2 * d:.2f} cm", widths[0], d) for d in depths]
    jobs = []
    for label, w, d in groups:
        for s in seeds:
            name = f"w{w:g}_d{d if d is not None else 'base'}_s{s}"
            jobs.append((label, name, variant(base, w, d, s, a.out)))
    results = {}
    with cf.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = {ex.submit(run, a.bin, cfg, name, a.out): label for label, name, cfg in jobs}
        for fut in cf.as_completed(futs):
            name, pred = fut.result()
            results.setdefault(futs[fut], []).append(pred)
            print(f"done {name}: peak {pred['peak_levitated_count']}, "
                  f"cloud top {1e3 * pred['cloud_top_at_peak_m']:.0f} mm, "
                  f"{pred['grains_total']} grains, {pred['wall_time_s']:.0f} s", flush=True)
    print()
    header = "| bed | grains | seeds | " + " | ".join(k[1] for k in KEYS) + " |"
    print(header)
    print("|" + "---|" * (3 + len(KEYS)))
    for label, _, _ in groups:
        rs = results[label]
        cells = []
        for key, _, scale in KEYS:
            v = [r[key] * scale for r in rs]
            sd = statistics.stdev(v) if len(v) > 1 else 0.0
            cells.append(f"{statistics.mean(v):.4g} ± {sd:.2g}")
        print(f"| {label} | {rs[0]['grains_total']} | {len(rs)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
