"""Whether training seeds agree: for each sweep over train.seed, how many seeds stood, their cost
over the floor (the best static linear policy of the same objective, for the same runs), and the
seed-to-seed spread (max/min over the seeds that stood) of the four required sway measures.

The bars (docs/results/floors.md): every seed stands in every run, its cost is within 1.25x of the
floor, and each spread is below 1.3 (people differ by 2-3x on these). Each sweep's summary.csv
(`python -m pendulum_core sweep`) holds one row per seed with survival, cost_vs_best_linear and the
measures of its final actor.

Usage: python -m pendulum_core study seeds [--seeds 0-9] [LABEL=]SWEEP_DIR ...
Writes runs/studies/seeds/report.md (or --out) and prints it."""

from __future__ import annotations

import argparse
import csv
import math
import pathlib
import sys
from dataclasses import dataclass

import numpy as np

from ..analysis.markdown import fmt
from ..paths import RUNS

MEASURES = ("ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz", "ap_f95_hz")
COST = "cost_vs_best_linear"
WITHIN, NEAR = 1.25, 2.0  # the bar, and a looser mark


@dataclass(frozen=True)
class Agreement:
    """One sweep's seeds. Arrays are per seed, in the summary's order."""

    label: str
    seeds: np.ndarray  # (n,) train.seed
    stood: np.ndarray  # (n,) bool: survived every evaluation run
    cost_ratio: np.ndarray  # (n,) cost over the floor
    measures: dict[str, np.ndarray]  # name -> (n,) the final actor's sway measure
    within: int  # measures inside people's 5th-95th percentiles, over the seeds
    measured: int  # measures counted

    @property
    def spread(self) -> dict[str, float]:
        """max/min of each measure over the seeds that stood (nan if none stood)."""
        out = {}
        for m, v in self.measures.items():
            x = v[self.stood & np.isfinite(v) & (v > 0)]
            out[m] = float(x.max() / x.min()) if x.size else math.nan
        return out


def _float(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _seed_range(text: str) -> tuple[int, int]:
    lo, sep, hi = text.partition("-")
    try:
        return (int(lo), int(hi if sep else lo))
    except ValueError:
        raise ValueError(f"--seeds: a seed or a range A-B, got {text!r}") from None


def _agreement(rows: list[dict], label: str) -> Agreement:
    col = lambda k: np.array([_float(r.get(k)) for r in rows])
    return Agreement(label=label, seeds=col("train.seed").astype(int), stood=col("survival") == 1.0,
                     cost_ratio=col(COST), measures={m: col(m) for m in MEASURES},
                     within=int(np.nansum(col("n_within"))), measured=int(np.nansum(col("n_measures"))))


def agreements(summary_csv: pathlib.Path, label: str, seeds: tuple[int, int] | None = None) -> list[Agreement]:
    """The seeds of one sweep's summary.csv (optionally those in the inclusive range `seeds`), one
    Agreement per setting of its other swept keys (a list sweep crossed with seeds), labelled by
    those keys' values after `label`."""
    with open(summary_csv, newline="") as f:
        reader = csv.DictReader(f)
        rows, columns = list(reader), reader.fieldnames or []
    needed = {"train.seed", "survival", COST}  # the measures are absent where no seed stood
    missing = needed - set(columns)
    if missing:
        raise ValueError(f"{summary_csv}: no column {', '.join(sorted(missing))} (a sweep over train.seed with "
                         "the floor in its summary is needed)")
    rows = [r for r in rows if seeds is None or seeds[0] <= int(float(r["train.seed"])) <= seeds[1]]
    if not rows:
        raise ValueError(f"{summary_csv}: no seeds" + (f" in {seeds[0]}-{seeds[1]}" if seeds else ""))
    # The swept keys are the columns between id and status.
    swept = columns[1:columns.index("status")] if "status" in columns else []
    others = [k for k in swept if k != "train.seed"]
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in others), []).append(r)
    out = []
    for key, members in groups.items():
        setting = ", ".join(f"{k} {v}" for k, v in zip(others, key) if v not in ("", "None"))
        out.append(_agreement(members, f"{label}: {setting}" if setting else label))
    return out


HEADER = ("| sweep | stood | median cost / floor | within 1.25x | within 2x | worst | "
          "spread: RMS / velocity / F50 / F95 | measures within people's range |")


def markdown_row(a: Agreement) -> str:
    r = a.cost_ratio
    spread = a.spread
    return (f"| {a.label} | {int(a.stood.sum())}/{a.stood.size} | {fmt(float(np.nanmedian(r)))} | "
            f"{int(np.sum(r <= WITHIN))} | {int(np.sum(r <= NEAR))} | {fmt(float(np.nanmax(r)))} | "
            + " / ".join(f"{spread[m]:.1f}" for m in MEASURES) + f" | {a.within}/{a.measured} |")


def markdown(rows: list[Agreement]) -> list[str]:
    return [HEADER, "|" + "---|" * 8, *(markdown_row(a) for a in rows)]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study seeds", description=__doc__.splitlines()[0])
    ap.add_argument("sweeps", nargs="+", metavar="[LABEL=]SWEEP_DIR", help="sweep output folders (summary.csv)")
    ap.add_argument("--seeds", default=None, metavar="A-B", help="only these training seeds (e.g. 0-9, 10-19)")
    ap.add_argument("--out", default=None, help="output folder (default runs/studies/seeds)")
    args = ap.parse_args(argv)
    try:
        seeds = _seed_range(args.seeds) if args.seeds else None
        rows = []
        for item in args.sweeps:
            label, sep, folder = item.partition("=")
            folder = pathlib.Path(folder if sep else label)
            summary = folder / "summary.csv"
            if not summary.is_file():
                raise ValueError(f"{folder}: no summary.csv (run the sweep first)")
            rows += agreements(summary, label if sep else folder.name, seeds)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    command = "python -m pendulum_core study seeds " + " ".join(argv)
    text = "\n".join([f"`{command.strip()}`", "", *markdown(rows), ""])
    out = pathlib.Path(args.out) if args.out else RUNS / "studies" / "seeds"
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text(text)
    print(text)
    return 0
