"""The population table's ranges of the two-axis measures: resultant mean velocity, 95% ellipse
area and mean frequency, computed the dataset's way (reference.dataset_measures), with
BDSinfoCOP.txt's percentiles across subjects (87 young, 76 old; each subject the median of their
3 trials in a condition). Returns dataclasses; the two-axes study does the I/O."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .reference import MEASURES, TWO_AXIS_MEASURES, ReferenceRange


@dataclass(frozen=True)
class TwoAxisRow:
    name: str
    label: str
    unit: str
    model_median: float  # over runs
    model_min: float
    model_max: float
    reference: ReferenceRange
    within: bool  # the median in [p5, p95]


@dataclass(frozen=True)
class TwoAxisComparison:
    group: str
    runs: int
    rows: list[TwoAxisRow]
    ml_rms_mm: float  # median over runs
    ap_rms_mm: float
    per_run: list[dict[str, float]] = field(repr=False)


def population_ranges(table, age_group: str = "Young", vision: str = "Open", surface: str = "Firm"):
    """Percentiles across subjects of the table's COParea, COPvelo, COPmfreq (mm^2, mm/s, Hz)."""
    mask = table.select(age_group=age_group, vision=vision, surface=surface)
    out = {}
    for name, column, scale in (("ellipse_area_mm2", table.cop_area_cm2, 100.0),
                                ("resultant_velocity_mm_s", table.cop_velocity_cm_s, 10.0),
                                ("mean_frequency_hz", table.cop_mean_frequency_hz, 1.0)):
        v = np.array([np.nanmedian(column[mask & (table.subject == s)]) * scale
                      for s in np.unique(table.subject[mask])])
        v = v[np.isfinite(v)]
        p5, p50, p95 = np.percentile(v, [5, 50, 95])
        out[name] = ReferenceRange(float(p5), float(p50), float(p95), int(v.size), "metadata table")
    return out


def compare_population(per_run: list[dict[str, float]], table, *, age_group: str = "Young", vision: str = "Open",
                       surface: str = "Firm") -> TwoAxisComparison:
    """Runs measured the dataset's way (per_run: each run's two-axis measures and AP and ML RMS);
    the median over runs against the group's p5-p95."""
    if not per_run:
        raise ValueError("no standing runs to measure")
    ranges = population_ranges(table, age_group, vision, surface)
    rows = []
    for name in TWO_AXIS_MEASURES:
        label, unit, _, _ = MEASURES[name]
        v = np.array([r[name] for r in per_run])
        ref = ranges[name]
        med = float(np.median(v))
        rows.append(TwoAxisRow(name, label, unit, med, float(v.min()), float(v.max()), ref,
                               bool(ref.p5 <= med <= ref.p95)))
    group = f"{age_group.lower()} adults, eyes {vision.lower()}, {surface.lower()} surface"
    return TwoAxisComparison(group, len(per_run), rows, float(np.median([r["ml_rms_mm"] for r in per_run])),
                             float(np.median([r["ap_rms_mm"] for r in per_run])), per_run)
