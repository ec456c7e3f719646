#!/usr/bin/env python3
"""The fitted default against people, seed by seed, beside the thesis configuration: reads the
summaries of two seed sweeps and prints the README's table (markdown).

Usage: python -m pendulum_core.sweep configs/sweeps/default_seeds.json
       python -m pendulum_core.sweep configs/sweeps/thesis_seeds.json
       python tools/default_table.py [--default runs/sweeps/default_seeds] [--thesis runs/sweeps/thesis_seeds]

Part 4 of issue 10: each seed's COP within the young group's 5th-95th percentiles on AP RMS,
mean velocity, F50 and F95 (raw trials of ../shared/data), and the dataset's own one-axis-
comparable measures (resultant velocity, mean frequency) against its population table."""

from __future__ import annotations

import argparse
import csv
import pathlib
import sys

import numpy as np

from pendulum_core.reference import MEASURES, builtin_reference

ROOT = pathlib.Path(__file__).resolve().parents[1]
REQUIRED = ("ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz", "ap_f95_hz")


def load(folder: pathlib.Path) -> list[dict]:
    path = folder / "summary.csv"
    if not path.is_file():
        raise SystemExit(f"error: {path}: no summary (run the sweep first)")
    rows = list(csv.DictReader(path.open()))
    return sorted(rows, key=lambda r: int(float(r["train.seed"])))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--default", default=str(ROOT / "runs" / "sweeps" / "default_seeds"))
    ap.add_argument("--thesis", default=str(ROOT / "runs" / "sweeps" / "thesis_seeds"))
    args = ap.parse_args()
    default, thesis = load(pathlib.Path(args.default)), load(pathlib.Path(args.thesis))
    table = builtin_reference("Young", "Open", "Firm")
    seeds = [int(float(r["train.seed"])) for r in default]
    head = "| measure | people p5–p95 (p50) | " + " | ".join(f"default, seed {s}" for s in seeds) + \
        " | thesis config, seeds " + f"{int(float(thesis[0]['train.seed']))}–{int(float(thesis[-1]['train.seed']))} |"
    lines = [head, "|" + "---|" * (3 + len(seeds))]
    for name, (label, unit, comparable, note) in MEASURES.items():
        ref = table.ranges.get(name)
        if not comparable or ref is None or name not in default[0]:
            continue
        cells = []
        for r in default:
            v = float(r[name])
            inside = ref.p5 <= v <= ref.p95
            cells.append(f"{v:.3g}" + ("" if inside else " ✗"))
        t = np.array([float(r[name]) for r in thesis])
        mark = " **" if name in REQUIRED else " "
        src = "" if ref.source == "raw trials" else f" ({ref.n_subjects} subjects, the dataset's table)"
        lines.append(f"|{mark}{label} ({unit}){mark.strip()} | {ref.p5:.3g}–{ref.p95:.3g} ({ref.p50:.3g}){src} | "
                     + " | ".join(cells) + f" | {t.min():.3g}–{t.max():.3g} |")
    print("\n".join(lines))
    passed = [all(table.ranges[m].p5 <= float(r[m]) <= table.ranges[m].p95 for m in REQUIRED) for r in default]
    print(f"\nseeds within the range on all of {', '.join(REQUIRED)}: {sum(passed)} of {len(passed)}"
          f" ({', '.join(str(s) for s, ok in zip(seeds, passed) if not ok) or 'none'} failing)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
