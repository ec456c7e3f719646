"""The fitted default against people, seed by seed, beside the thesis configuration.

Trains (or, where done, reads) the two seed sweeps configs/studies/default/sweeps/default_seeds.json
and configs/studies/thesis/sweeps/thesis_seeds.json, and tabulates each seed's sway measures under
the evaluation protocol against the young group's 5th-95th percentiles: the required measures
(AP RMS, mean velocity, F50, F95; raw trials of ../shared/data) and the dataset's own one-axis-
comparable measures (resultant velocity, mean frequency; its population table).

Usage: python -m pendulum_core study default [--workers N] [--out runs/studies/default]
Writes OUT/report.md and prints it."""

from __future__ import annotations

import argparse
import csv
import pathlib
import sys

import numpy as np

from ..analysis.reference import MEASURES
from ..experiments import protocol, sweep
from ..paths import ROOT, RUNS, study_config

SWEEPS = {"default": study_config("default", "sweeps/default_seeds.json"),
          "thesis": study_config("thesis", "sweeps/thesis_seeds.json")}


def load_summary(folder: pathlib.Path) -> list[dict]:
    """A seed sweep's summary rows, in seed order."""
    path = pathlib.Path(folder) / "summary.csv"
    if not path.is_file():
        raise SystemExit(f"error: {path}: no summary (run the sweep first)")
    rows = list(csv.DictReader(path.open()))
    return sorted(rows, key=lambda r: int(float(r["train.seed"])))


def table_lines(default: list[dict], thesis: list[dict]) -> list[str]:
    """The Markdown table: each default seed's value (a cross where outside people's range) and the
    thesis configuration's range over its seeds; the last line counts the seeds that pass."""
    table = protocol.DEFAULT.reference()
    seeds = [int(float(r["train.seed"])) for r in default]
    thesis_seeds = f"{int(float(thesis[0]['train.seed']))}–{int(float(thesis[-1]['train.seed']))}"
    lines = ["| measure | people p5–p95 (p50) | " + " | ".join(f"default, seed {s}" for s in seeds) +
             f" | thesis config, seeds {thesis_seeds} |", "|" + "---|" * (3 + len(seeds))]
    for name, (label, unit, comparable, _) in MEASURES.items():
        ref = table.ranges.get(name)
        if not comparable or ref is None or name not in default[0]:
            continue
        cells = [f"{float(r[name]):.3g}" + ("" if ref.p5 <= float(r[name]) <= ref.p95 else " ✗") for r in default]
        t = np.array([float(r[name]) for r in thesis])
        mark = " **" if name in protocol.REQUIRED_MEASURES else " "
        src = "" if ref.source == "raw trials" else f" ({ref.n_subjects} subjects, the dataset's table)"
        lines.append(f"|{mark}{label} ({unit}){mark.strip()} | {ref.p5:.3g}–{ref.p95:.3g} ({ref.p50:.3g}){src} | "
                     + " | ".join(cells) + f" | {t.min():.3g}–{t.max():.3g} |")
    passed = [protocol.within_required({m: float(r[m]) for m in protocol.REQUIRED_MEASURES if r.get(m)}, table)
              for r in default]
    failing = ", ".join(str(s) for s, ok in zip(seeds, passed) if not ok) or "none"
    lines += ["", f"Seeds within the range on all of {', '.join(protocol.REQUIRED_MEASURES)}: "
                  f"{sum(passed)} of {len(passed)} ({failing} failing)."]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study default", description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, help="points trained at once (default: every core)")
    ap.add_argument("--default", help="a done default seed sweep's folder (instead of training the sweep)")
    ap.add_argument("--thesis", help="a done thesis seed sweep's folder (instead of training the sweep)")
    ap.add_argument("--out", default=str(RUNS / "studies" / "default"))
    args = ap.parse_args(argv)
    folders = {name: pathlib.Path(getattr(args, name)) if getattr(args, name) else sweep.run(path, workers=args.workers)
               for name, path in SWEEPS.items()}
    lines = ["# The fitted default against people", "",
             f"Seed sweeps: {', '.join(str(p.relative_to(ROOT)) for p in SWEEPS.values())}; each seed "
             f"evaluated by the protocol ({protocol.DEFAULT.runs} runs of {protocol.DEFAULT.seconds:g} s from seed "
             f"{protocol.DEFAULT.seed0}).", "",
             *table_lines(load_summary(folders["default"]), load_summary(folders["thesis"])), ""]
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
