"""The distance between a model and a person: what the fits minimise.

    D = sum_m w_m * ln(model_m / target_m)^2  +  w_psd * mean_k (ln P_model(f_k) - ln P_target(f_k))^2

over the AP measures m in MEASURES (RMS, mean velocity, F50, F80, F95, power below 1 Hz) and
the Welch PSD bins f_k of the target in PSD_BAND_HZ (0.05-5 Hz). Every weight is 1 by default,
so a model whose every measure is off by a factor r, and its spectrum by r^2 in power, is at
6 ln(r)^2 + 4 ln(r)^2. Log-ratios make a factor 2 too high and a factor 2 too low equally bad,
and the units drop out.

Both sides go through one measures function, `profile`. The model's COP first loses its
first 5 s (the transient) and gets the zero-lag 10 Hz low-pass that the recordings already
had (metrics.md); the recordings are used as published. A target is one subject (the median
of their trials) or a group (the median over subjects of each subject's median), taken per
measure and per PSD bin; several model runs are reduced by the same median."""

from __future__ import annotations

import dataclasses
import functools
import pathlib
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from . import sway
from .data import CopTrial, hbedb_trial_files, load_hbedb_metadata, load_hbedb_trial
from .reference import axis_summary

# Measures of the distance: a subset of reference.MEASURES, by the same names.
MEASURES: tuple[str, ...] = ("ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz", "ap_f80_hz", "ap_f95_hz",
                             "ap_power_below_1hz")
PSD_BAND_HZ: tuple[float, float] = (0.05, 5.0)


@dataclass(frozen=True)
class SwayProfile:
    """What the distance compares: the AP measures and the PSD in the band, shape (k,)."""

    values: dict[str, float]  # MEASURES, in reference.MEASURES units
    f_hz: np.ndarray  # (k,) bins in PSD_BAND_HZ
    psd_mm2_hz: np.ndarray  # (k,)


@dataclass(frozen=True)
class Target:
    """A person or a group, reduced to one profile."""

    name: str  # "subject 3, eyes open, firm" or "young adults, eyes open, firm"
    profile: SwayProfile
    trials: tuple[str, ...]  # the trial ids used
    subjects: tuple[int, ...]
    vision: str = "Open"  # the trials' condition: "Open" or "Closed"
    # The body: a subject's standing height (m) and mass (kg), a group's medians over its
    # subjects; None where unknown (a simulated target).
    height_m: float | None = None
    mass_kg: float | None = None
    ml_profile: SwayProfile | None = None  # the same reduction of the ML COP (COPy), what a two-axis model fits
    surface: str = "Firm"  # the trials' surface: "Firm" or "Foam"


@dataclass(frozen=True)
class Weights:
    """Weight of each term; 0 drops it."""

    measures: dict[str, float] = field(default_factory=lambda: {m: 1.0 for m in MEASURES})
    psd: float = 1.0

    def __post_init__(self):
        unknown = sorted(set(self.measures) - set(MEASURES))
        if unknown:
            raise ValueError(f"unknown distance measure(s) {unknown}; known: {list(MEASURES)}")
        for name, w in [*self.measures.items(), ("psd", self.psd)]:
            if not (np.isfinite(w) and w >= 0):
                raise ValueError(f"distance weight {name!r} must be a finite number >= 0, got {w!r}")


@dataclass(frozen=True)
class Distance:
    total: float
    terms: dict[str, float]  # w_m ln(model_m/target_m)^2 per measure, and "psd"
    log_ratios: dict[str, float]  # ln(model_m/target_m): the sign says too high or too low


def profile(x_mm, fs: float) -> SwayProfile:
    """The one measures function: a signal, already preprocessed, to its profile."""
    values, spectrum = axis_summary(np.asarray(x_mm, dtype=float), fs)
    lo, hi = PSD_BAND_HZ
    band = (spectrum.f_hz >= lo * (1 - 1e-9)) & sway.at_or_below(spectrum.f_hz, hi)
    return SwayProfile({m: float(values[m]) for m in MEASURES}, spectrum.f_hz[band], spectrum.psd_mm2_hz[band])


# The axis a profile measures, as the model numbers them: anterior-posterior (the default), medio-lateral.
AXES: tuple[str, ...] = tuple(_core.AXIS_NAMES)


def check_axis(axis: str) -> str:
    if axis not in AXES:
        raise ValueError(f"axis must be one of {AXES}, got {axis!r}")
    return axis


def trial_profile(trial: CopTrial, *, axis: str = "ap") -> SwayProfile:
    """Profile of one recording, used whole and unfiltered: its AP COP (COPx), or ML (COPy)."""
    return profile(trial.ap_mm if check_axis(axis) == "ap" else trial.ml_mm, trial.fs_hz)


def median_profile(profiles: list[SwayProfile]) -> SwayProfile:
    """Median per measure and per PSD bin; every profile must share the bins."""
    if not profiles:
        raise ValueError("no profiles to reduce")
    f = profiles[0].f_hz
    for p in profiles[1:]:
        if p.f_hz.shape != f.shape or not np.allclose(p.f_hz, f):
            raise ValueError("profiles have different PSD bins (signals of different lengths)")
    values = {m: float(np.median([p.values[m] for p in profiles])) for m in MEASURES}
    return SwayProfile(values, f, np.median([p.psd_mm2_hz for p in profiles], axis=0))


def distance(model: SwayProfile, target: SwayProfile, weights: Weights = Weights()) -> Distance:
    """D of the module docstring. The model's log-PSD is interpolated (linearly in ln f) onto
    the target's bins where the two grids differ."""
    terms, ratios = {}, {}
    for m in MEASURES:
        ratios[m] = float(np.log(model.values[m] / target.values[m]))
        terms[m] = weights.measures.get(m, 0.0) * ratios[m] ** 2
    log_model = np.log(model.psd_mm2_hz)
    if model.f_hz.shape != target.f_hz.shape or not np.allclose(model.f_hz, target.f_hz):
        log_model = np.interp(np.log(target.f_hz), np.log(model.f_hz), log_model)
    terms["psd"] = weights.psd * float(np.mean((log_model - np.log(target.psd_mm2_hz)) ** 2))
    total = float(sum(terms.values()))
    return Distance(total if np.isfinite(total) else float("inf"), terms, ratios)


# --- targets from the data ----------------------------------------------------------------

@functools.lru_cache(maxsize=4)
def _table(data_dir: str):
    return load_hbedb_metadata(pathlib.Path(data_dir) / "hbedb" / "trials.csv")


@functools.lru_cache(maxsize=4)
def _all_trials(data_dir: str) -> tuple[CopTrial, ...]:
    return tuple(load_hbedb_trial(path, _table(data_dir)) for path in hbedb_trial_files(data_dir))


def anthropometry(data_dir, subjects) -> dict[str, float]:
    """height_m and mass_kg of one subject, or the medians over several (trials.csv)."""
    table = _table(str(pathlib.Path(data_dir).resolve()))
    height, mass = np.median([table.anthropometry(s) for s in subjects], axis=0)
    return {"height_m": float(height), "mass_kg": float(mass)}


def all_trials(data_dir) -> tuple[CopTrial, ...]:
    """Every HBEDB trial under DATA (loaded once per folder)."""
    return _all_trials(str(pathlib.Path(data_dir).resolve()))


def _trials(data_dir, **group) -> list[CopTrial]:
    return [t for t in all_trials(data_dir)
            if all(getattr(t, k) == v for k, v in group.items() if v is not None)]


def _condition(vision: str, surface: str) -> str:
    return f"eyes {vision.lower()}, {surface.lower()} surface"


def subject_target(data_dir, subject: int, *, vision: str = "Open", surface: str = "Firm") -> Target:
    """One subject: the median of their trials in the condition; their own height and mass."""
    trials = _trials(data_dir, subject=int(subject), vision=vision, surface=surface)
    if not trials:
        raise ValueError(f"no trials of subject {subject} with eyes {vision!r} on a {surface!r} surface under "
                         f"{pathlib.Path(data_dir) / 'hbedb' / 'trials'}")
    return Target(f"subject {subject}, {_condition(vision, surface)}",
                  median_profile([trial_profile(t) for t in trials]),
                  tuple(t.name for t in trials), (int(subject),), vision, **anthropometry(data_dir, [int(subject)]),
                  ml_profile=median_profile([trial_profile(t, axis="ml") for t in trials]))


def group_target(data_dir, *, age_group: str = "Young", vision: str = "Open", surface: str = "Firm",
                 axis: str = "ap") -> Target:
    """A group: per measure and PSD bin, the median over subjects of each subject's median (of
    the AP COP, or with axis="ml" of the ML COP); its body, the median height and mass."""
    trials = _trials(data_dir, age_group=age_group, vision=vision, surface=surface)
    if not trials:
        raise ValueError(f"no trials of age group {age_group!r} with eyes {vision!r} on a {surface!r} surface under "
                         f"{pathlib.Path(data_dir) / 'hbedb' / 'trials'}")
    subjects = sorted({t.subject for t in trials})

    def reduced(axis):
        return median_profile([median_profile([trial_profile(t, axis=axis) for t in trials if t.subject == s])
                               for s in subjects])

    label = "" if axis == "ap" else f", {axis.upper()} COP"
    return Target(f"{age_group.lower()} adults, {_condition(vision, surface)}{label}", reduced(axis),
                  tuple(t.name for t in trials), tuple(subjects), vision, **anthropometry(data_dir, subjects),
                  ml_profile=reduced("ml") if axis == "ap" else None)


def recording_target(trials: list[CopTrial], *, height_m: float | None = None, mass_kg: float | None = None,
                     vision: str = "Open") -> Target:
    """A lab's own recordings (data.load_cop_csv, data.load_cop_c3d) as a target: the median of
    their profiles, with the person's height (m) and mass (kg) where known."""
    if not trials:
        raise ValueError("no recordings given")
    names = tuple(t.name for t in trials)
    try:
        ml = median_profile([trial_profile(t, axis="ml") for t in trials])
    except ValueError:  # no ML signal (a one-axis recording): only a one-axis model can fit it
        ml = None
    return Target(f"recordings {', '.join(names)}", median_profile([trial_profile(t) for t in trials]), names, (),
                  vision, height_m, mass_kg, ml)


def parse_target(spec: str, data_dir) -> Target:
    """'subject:3[:Closed]' or 'group:Young[:Open[:Firm]]' (the command line's --target)."""
    kind, _, rest = spec.partition(":")
    parts = [p for p in rest.split(":") if p]
    if kind == "subject" and 1 <= len(parts) <= 3 and parts[0].isdigit():
        return subject_target(data_dir, int(parts[0]), **dict(zip(("vision", "surface"), parts[1:])))
    if kind == "group" and len(parts) <= 3:
        return group_target(data_dir, **dict(zip(("age_group", "vision", "surface"), parts)))
    raise ValueError(f"--target {spec!r}: expected subject:N[:Open|Closed] or group:Young|Old[:Open|Closed[:Firm]]")


def profile_to_dict(p: SwayProfile) -> dict:
    return {"values": p.values, "f_hz": p.f_hz.tolist(), "psd_mm2_hz": p.psd_mm2_hz.tolist()}


def target_to_dict(t: Target) -> dict:
    d = dataclasses.asdict(t)
    d["profile"] = profile_to_dict(t.profile)
    d["ml_profile"] = None if t.ml_profile is None else profile_to_dict(t.ml_profile)
    return d
