"""The population table's ranges of the two-axis measures: resultant mean velocity, 95% ellipse
area and mean frequency, computed the dataset's way (reference.dataset_measures), with
BDSinfoCOP.txt's percentiles across subjects (87 young, 76 old; each subject the median of their
3 trials in a condition), and a group of it as a fit's target: the median over its subjects of
each measure, which a two-axis model's runs, measured the same way, are compared with by
w ln(model / target)^2 per measure. Returns dataclasses; the two-axes study and the fit do the I/O."""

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


@dataclass(frozen=True)
class PopulationTarget:
    """A group of the population table as a fit's target."""

    name: str  # "young adults, eyes open, firm surface (population table)"
    values: dict[str, float]  # TWO_AXIS_MEASURES: the median over subjects of each subject's median
    subjects: tuple[int, ...]
    vision: str  # "Open" or "Closed"
    surface: str  # "Firm" or "Foam"
    height_m: float  # the subjects' median standing height, m
    mass_kg: float  # and body mass, kg


# The surfaces a model can stand on. Foam is modelled as its sensory effect only (env.on_foam adds
# the foam_noise_* fields to the non-visual channel's noise); its compliance is not modelled.
MODELLED_SURFACES: tuple[str, ...] = ("Firm", "Foam")


def population_ranges(table, age_group: str = "Young", vision: str = "Open", surface: str = "Firm"):
    """Percentiles across subjects of the table's COParea, COPvelo, COPmfreq (mm^2, mm/s, Hz)."""
    mask = table.select(age_group=age_group, vision=vision, surface=surface)
    out = {}
    for name, v in per_subject_values(table, np.unique(table.subject[mask]), vision, surface).items():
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


def population_target(table, age_group: str = "Young", vision: str = "Open", surface: str = "Firm") -> PopulationTarget:
    """The table's group as a target: each two-axis measure's median across subjects (of each
    subject's median over their trials), and the subjects' median height and mass."""
    if surface not in MODELLED_SURFACES:
        raise ValueError(f"population target on a {surface!r} surface: the model stands on "
                         f"{' or '.join(MODELLED_SURFACES)} only")
    mask = table.select(age_group=age_group, vision=vision, surface=surface)
    subjects = np.unique(table.subject[mask])
    if subjects.size == 0:
        raise ValueError(f"{table.path}: no trials of age group {age_group!r} with eyes {vision!r} on a "
                         f"{surface!r} surface")
    ranges = population_ranges(table, age_group, vision, surface)
    height, mass = np.median([table.anthropometry(int(s)) for s in subjects], axis=0)
    name = f"{age_group.lower()} adults, eyes {vision.lower()}, {surface.lower()} surface (population table)"
    return PopulationTarget(name, {m: ranges[m].p50 for m in TWO_AXIS_MEASURES}, tuple(int(s) for s in subjects),
                            vision, surface, float(height), float(mass))


def per_subject_values(table, subjects, vision: str = "Open", surface: str = "Firm") -> dict[str, np.ndarray]:
    """Each subject's median of each two-axis measure over their trials in the condition (mm^2,
    mm/s, Hz), shape (subjects,) per measure: the units a population target's bootstrap resamples."""
    mask = table.select(vision=vision, surface=surface)
    out = {}
    for name, column, scale in (("ellipse_area_mm2", table.cop_area_cm2, 100.0),
                                ("resultant_velocity_mm_s", table.cop_velocity_cm_s, 10.0),
                                ("mean_frequency_hz", table.cop_mean_frequency_hz, 1.0)):
        out[name] = np.array([np.nanmedian(column[mask & (table.subject == s)]) * scale for s in subjects])
    return out


def population_terms(per_run: list[dict[str, float]], target: PopulationTarget,
                     weight: float = 1.0) -> tuple[dict[str, float], dict[str, float]]:
    """The fit's population terms of two-axis runs (each run's dataset_measures): per measure,
    weight * ln(median over runs / target)^2, and the medians; both keyed "population:MEASURE"."""
    if not per_run:
        raise ValueError("no runs to measure")
    values = {m: float(np.median([r[m] for r in per_run])) for m in TWO_AXIS_MEASURES}
    terms = {f"population:{m}": weight * float(np.log(values[m] / target.values[m])) ** 2 for m in TWO_AXIS_MEASURES}
    return terms, {f"population:{m}": v for m, v in values.items()}


def parse_population_target(spec: str, data_dir) -> PopulationTarget:
    """'population:Young|Old[:Open|Closed[:Firm|Foam]]' (the fit's --target), from DATA/hbedb/BDSinfoCOP.txt."""
    import pathlib

    from .data import load_hbedb_metadata

    kind, _, rest = spec.partition(":")
    parts = [p for p in rest.split(":") if p]
    if kind != "population" or not 1 <= len(parts) <= 3:
        raise ValueError(f"--target {spec!r}: expected population:Young|Old[:Open|Closed[:Firm|Foam]]")
    table = load_hbedb_metadata(pathlib.Path(data_dir) / "hbedb" / "BDSinfoCOP.txt")
    return population_target(table, **dict(zip(("age_group", "vision", "surface"), parts)))


@dataclass(frozen=True)
class ConditionQuotients:
    """People's eyes-closed/eyes-open quotients on one surface: each subject's closed median over
    their open median, over the subjects with trials in both conditions."""

    surface: str
    subjects: int
    per_subject: dict[str, np.ndarray]  # measure -> (subjects,), finite only
    median: dict[str, float]
    q25: dict[str, float]
    q75: dict[str, float]


def surface_quotients(table, age_group: str = "Young", surface: str = "Firm") -> ConditionQuotients:
    """The eyes-closed/open quotients of the two-axis measures on `surface`, subject by subject."""
    def subjects(vision):
        return set(np.unique(table.subject[table.select(age_group=age_group, vision=vision, surface=surface)]))

    both = sorted(subjects("Open") & subjects("Closed"))
    if not both:
        raise ValueError(f"{table.path}: no {age_group} subject with both eyes conditions on {surface}")
    opened = per_subject_values(table, both, "Open", surface)
    closed = per_subject_values(table, both, "Closed", surface)
    per = {}
    for m in TWO_AXIS_MEASURES:
        q = closed[m] / opened[m]
        per[m] = q[np.isfinite(q)]
    return ConditionQuotients(surface, len(both), per, {m: float(np.median(q)) for m, q in per.items()},
                              {m: float(np.percentile(q, 25)) for m, q in per.items()},
                              {m: float(np.percentile(q, 75)) for m, q in per.items()})
