"""Eyes open and eyes closed: the Romberg quotients of the data and of the model.

The Romberg quotient of a measure is its eyes-closed value over its eyes-open value. For the
data it is taken per subject, from the subject's median over their trials in each condition
(the medians the distance's targets use), and summarised over subjects by the median and the
interquartile range. For the model it is the ratio of the median measures of runs with the
eyes closed and open, under the same seeds. The model's vision is a second sensory channel
fused by inverse variance (docs/model.md); closing the eyes removes it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import distance as dist

# The measures whose quotients the vision study compares.
ROMBERG_MEASURES: tuple[str, ...] = ("ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz")


@dataclass(frozen=True)
class RombergData:
    """Per-subject eyes-closed / eyes-open ratios, and their summary over subjects."""

    subjects: tuple[int, ...]
    ratios: dict[str, np.ndarray]  # measure -> (n_subjects,) ratios, in `subjects` order
    median: dict[str, float]
    q25: dict[str, float]
    q75: dict[str, float]


@dataclass(frozen=True)
class RombergComparison:
    """The model's quotients against the data's."""

    model: dict[str, float]  # measure -> ratio
    data: RombergData
    same_direction: dict[str, bool]  # the model's ratio is on the same side of 1 as the data's median
    within_iqr: dict[str, bool]  # q25 <= model ratio <= q75


def subject_romberg(data_dir, *, age_group: str | None = "Young", surface: str = "Firm", subjects=None,
                    measures: tuple[str, ...] = ROMBERG_MEASURES) -> RombergData:
    """The quotients of every subject (of `age_group`, or all with None; or those in `subjects`)
    with trials in both conditions."""
    trials = [t for t in dist.all_trials(data_dir) if t.surface == surface and
              (t.subject in subjects if subjects is not None else age_group is None or t.age_group == age_group)]
    subjects = sorted({t.subject for t in trials if t.vision == "Open"} & {t.subject for t in trials if t.vision == "Closed"})
    if not subjects:
        raise ValueError(f"no subject of age group {age_group!r} has trials with eyes open and closed on a "
                         f"{surface!r} surface under {data_dir}")
    ratios = {m: [] for m in measures}
    for s in subjects:
        medians = {v: dist.median_profile([dist.trial_profile(t) for t in trials if t.subject == s and t.vision == v])
                   for v in ("Open", "Closed")}
        for m in measures:
            ratios[m].append(medians["Closed"].values[m] / medians["Open"].values[m])
    arrays = {m: np.array(r) for m, r in ratios.items()}
    return RombergData(tuple(subjects), arrays, {m: float(np.median(a)) for m, a in arrays.items()},
                       {m: float(np.percentile(a, 25)) for m, a in arrays.items()},
                       {m: float(np.percentile(a, 75)) for m, a in arrays.items()})


def model_romberg(open_profile: dist.SwayProfile, closed_profile: dist.SwayProfile,
                  measures: tuple[str, ...] = ROMBERG_MEASURES) -> dict[str, float]:
    """The model's quotients from its eyes-open and eyes-closed profiles."""
    return {m: closed_profile.values[m] / open_profile.values[m] for m in measures}


def compare(model: dict[str, float], data: RombergData) -> RombergComparison:
    return RombergComparison(
        model, data,
        {m: (r > 1) == (data.median[m] > 1) for m, r in model.items()},
        {m: data.q25[m] <= r <= data.q75[m] for m, r in model.items()})
