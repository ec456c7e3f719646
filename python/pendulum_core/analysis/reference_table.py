"""Regenerate the built-in reference table from the Human Balance Evaluation Database.

Usage: python -m pendulum_core reference-table [--data ../shared/data] [--out python/pendulum_core/analysis/reference_data/hbedb_reference.json]"""

from __future__ import annotations

import argparse
import json
import pathlib

from ..paths import DATA
from .reference import BUILTIN, CITATION, reference_ranges


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core reference-table", description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--out", default=str(BUILTIN))
    args = ap.parse_args(argv)
    tables = []
    for age in ("Young", "Old"):
        for vision in ("Open", "Closed"):
            t = reference_ranges(args.data, age_group=age, vision=vision)
            d = t.to_dict()
            d["provenance"] = d["provenance"].replace(str(pathlib.Path(args.data)), "DATA")
            tables.append(d)
            r = t.ranges
            print(f"{t.group}: {r['resultant_velocity_mm_s'].n_subjects} subjects in the table, "
                  f"{r['ap_rms_mm'].n_subjects} with raw trials; speed p50 {r['resultant_velocity_mm_s'].p50:.1f} mm/s")
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"citation": CITATION, "generated_by": "python -m pendulum_core reference-table",
                               "tables": tables}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0
