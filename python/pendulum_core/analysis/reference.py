"""Reference ranges of healthy quiet standing, and the comparison of a model with them.

A group (age Young/Old, eyes Open/Closed, firm surface) is summarised by the 5th, 50th and
95th percentiles across subjects of each measure, each subject first reduced to the median
of their trials. The dataset's own per-trial values (COParea, COPvelo, COPmfreq of
BDSinfoCOP.txt: 87 young and 76 old subjects) give the population ranges; the measures
that table lacks (RMS, F50, F95, ...) come from the raw trials in ../shared/data, which
cover subjects 1-10 only. Data: Santos & Duarte 2016, PeerJ 4:e2648 (CC BY 4.0).

Within the healthy range = between the 5th and 95th percentiles (shared/spec/metrics.md)."""

from __future__ import annotations

import json
import pathlib
from dataclasses import asdict, dataclass, field

import numpy as np

from . import sway
from .data import CopTrial, hbedb_trial_files, load_hbedb_metadata, load_hbedb_trial

CITATION = ("Santos DA, Duarte M (2016). A public data set of human balance evaluations. PeerJ 4:e2648, "
            "doi:10.7717/peerj.2648. CC BY 4.0.")
BUILTIN = pathlib.Path(__file__).with_name("reference_data") / "hbedb_reference.json"

# name: (label, unit, comparable for a one-axis (AP) model, note)
MEASURES: dict[str, tuple[str, str, bool, str]] = {
    "ap_rms_mm": ("AP RMS", "mm", True, ""),
    "ap_range_mm": ("AP range", "mm", True, ""),
    "ap_mean_velocity_mm_s": ("AP mean velocity", "mm/s", True, ""),
    "ap_f_peak_hz": ("AP F_peak", "Hz", True, ""),
    "ap_f_mean_hz": ("AP F_mean (0-5 Hz)", "Hz", True, ""),
    "ap_f50_hz": ("AP F50", "Hz", True, ""),
    "ap_f80_hz": ("AP F80", "Hz", True, ""),
    "ap_f95_hz": ("AP F95", "Hz", True, ""),
    "ap_power_below_1hz": ("AP power below 1 Hz", "fraction", True, ""),
    "resultant_velocity_mm_s": ("resultant mean velocity", "mm/s", True,
                                "model: AP only, so it understates a two-axis speed"),
    "mean_frequency_hz": ("mean frequency (dataset's way)", "Hz", True, "model: AP only"),
    "ellipse_area_mm2": ("95% ellipse area", "mm^2", False, "needs two axes; the model has one"),
}
# A two-axis model measures these three the dataset's way, on AP and ML together:
TWO_AXIS_MEASURES = ("resultant_velocity_mm_s", "ellipse_area_mm2", "mean_frequency_hz")


@dataclass(frozen=True)
class ReferenceRange:
    p5: float
    p50: float
    p95: float
    n_subjects: int
    source: str  # "metadata table" or "raw trials"


@dataclass(frozen=True)
class ReferenceSpectrum:
    """AP PSD of the group across subjects (each subject's median over trials): shape (k,)."""

    f_hz: np.ndarray
    p5: np.ndarray  # mm^2/Hz
    p50: np.ndarray
    p95: np.ndarray
    n_subjects: int


@dataclass(frozen=True)
class ReferenceTable:
    age_group: str
    vision: str
    surface: str
    ranges: dict[str, ReferenceRange]
    spectrum: ReferenceSpectrum | None
    provenance: str
    citation: str = CITATION

    @property
    def group(self) -> str:
        return f"{self.age_group.lower()} adults, eyes {self.vision.lower()}, {self.surface.lower()} surface"

    def to_dict(self) -> dict:
        d = asdict(self)
        if self.spectrum is not None:
            d["spectrum"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d["spectrum"].items()}
        return d

    @staticmethod
    def from_dict(d: dict) -> "ReferenceTable":
        spec = d.get("spectrum")
        return ReferenceTable(
            age_group=d["age_group"], vision=d["vision"], surface=d["surface"],
            ranges={k: ReferenceRange(**v) for k, v in d["ranges"].items()},
            spectrum=None if spec is None else ReferenceSpectrum(
                **{k: (np.asarray(v) if isinstance(v, list) else v) for k, v in spec.items()}),
            provenance=d["provenance"], citation=d.get("citation", CITATION),
        )


def hbedb_measures(trial: CopTrial) -> dict[str, float]:
    """COParea (mm^2), COPvelo (mm/s) and COPmfreq (Hz) of a recording (dataset_measures)."""
    return dataset_measures(trial.ap_mm, trial.ml_mm, trial.fs_hz)


def dataset_measures(ap_mm, ml_mm, fs: float) -> dict[str, float]:
    """COParea (mm^2), COPvelo (mm/s) and COPmfreq (Hz) of two COP axes computed as the dataset
    computed them (../shared/data/README.md): F-distribution ellipse; resultant speed; Welch with
    nperseg n/2, noverlap n/4, constant detrend, full band, axes weighted by total power. The
    same function measures a recording and a two-axis model run."""
    ap, ml = np.asarray(ap_mm, dtype=float), np.asarray(ml_mm, dtype=float)
    n = ap.size
    area = sway.prediction_ellipse_area(ap, ml)
    velocity = sway.planar_measures(ap, ml, fs).resultant_mean_velocity_mm_s
    spectra = [sway.welch_psd(x, fs, nperseg=n // 2, noverlap=n // 4, detrend="constant") for x in (ap, ml)]
    power = [s.psd_mm2_hz.sum() for s in spectra]
    mf = sum(sway.mean_frequency(s) * w for s, w in zip(spectra, power)) / sum(power)
    return {"ellipse_area_mm2": area, "resultant_velocity_mm_s": velocity, "mean_frequency_hz": mf}


def axis_summary(x_mm: np.ndarray, fs: float, *, t_skip_s: float = 0.0,
                 lowpass_hz: float | None = None) -> tuple[dict[str, float], sway.Spectrum]:
    """The one-axis measures of MEASURES for a signal, and its Welch spectrum."""
    m = sway.sway_measures(x_mm, fs, t_skip_s=t_skip_s, lowpass_hz=lowpass_hz)
    t, s = m.time, m.spectral
    values = {
        "ap_rms_mm": t.rms_mm, "ap_range_mm": t.range_mm, "ap_mean_velocity_mm_s": t.mean_velocity_mm_s,
        "ap_f_peak_hz": s.f_peak_hz, "ap_f_mean_hz": s.f_mean_hz, "ap_f50_hz": s.f50_hz, "ap_f80_hz": s.f80_hz,
        "ap_f95_hz": s.f95_hz, "ap_power_below_1hz": s.power_below_1hz,
    }
    return values, m.spectrum


def _percentiles(per_subject: list[float], source: str) -> ReferenceRange:
    v = np.asarray(per_subject, dtype=float)
    v = v[np.isfinite(v)]
    p5, p50, p95 = np.percentile(v, [5, 50, 95]) if v.size else (np.nan,) * 3
    return ReferenceRange(float(p5), float(p50), float(p95), int(v.size), source)


def reference_ranges(data_dir, age_group: str = "Young", vision: str = "Open",
                     surface: str = "Firm", f_max_hz: float = sway.F_MAX_HZ) -> ReferenceTable:
    """Percentiles across the subjects of a group, from DATA/hbedb."""
    hbedb = pathlib.Path(data_dir) / "hbedb"
    table = load_hbedb_metadata(hbedb / "BDSinfoCOP.txt")
    mask = table.select(age_group=age_group, vision=vision, surface=surface)
    ranges: dict[str, ReferenceRange] = {}
    for name, column, scale in (("ellipse_area_mm2", table.cop_area_cm2, 100.0),
                                ("resultant_velocity_mm_s", table.cop_velocity_cm_s, 10.0),
                                ("mean_frequency_hz", table.cop_mean_frequency_hz, 1.0)):
        per_subject = [np.nanmedian(column[mask & (table.subject == s)]) * scale
                       for s in np.unique(table.subject[mask])]
        ranges[name] = _percentiles(per_subject, "metadata table")

    # Raw trials for what the table lacks.
    by_subject: dict[int, list[dict]] = {}
    spectra: dict[int, list[np.ndarray]] = {}
    f_grid = None
    for path in hbedb_trial_files(data_dir):
        trial = load_hbedb_trial(path, table)
        if (trial.age_group, trial.vision, trial.surface) != (age_group, vision, surface):
            continue
        values, spectrum = axis_summary(trial.ap_mm, trial.fs_hz)
        by_subject.setdefault(trial.subject, []).append(values)
        band = sway.at_or_below(spectrum.f_hz, f_max_hz)
        if f_grid is None:
            f_grid = spectrum.f_hz[band]
        if spectrum.f_hz[band].shape == f_grid.shape and np.allclose(spectrum.f_hz[band], f_grid):
            spectra.setdefault(trial.subject, []).append(spectrum.psd_mm2_hz[band])
    for name in next(iter(by_subject.values()), [{}])[0]:
        per_subject = [float(np.median([v[name] for v in trials])) for trials in by_subject.values()]
        ranges[name] = _percentiles(per_subject, "raw trials")
    spectrum = None
    if spectra:
        per_subject = np.array([np.median(s, axis=0) for s in spectra.values()])
        p5, p50, p95 = np.percentile(per_subject, [5, 50, 95], axis=0)
        spectrum = ReferenceSpectrum(f_grid, p5, p50, p95, len(spectra))
    provenance = (f"{hbedb / 'BDSinfoCOP.txt'}: {ranges['ellipse_area_mm2'].n_subjects} subjects, per-subject "
                  f"median over their {surface.lower()}-surface eyes-{vision.lower()} trials; raw trials of "
                  f"{len(by_subject)} subjects from {hbedb / 'trials'} (already low-passed at 10 Hz).")
    return ReferenceTable(age_group, vision, surface, ranges, spectrum, provenance)


def builtin_reference(age_group: str = "Young", vision: str = "Open", surface: str = "Firm") -> ReferenceTable:
    """The packaged table (python -m pendulum_core reference-table writes it from the data)."""
    tables = json.loads(BUILTIN.read_text())["tables"]
    for t in tables:
        if (t["age_group"], t["vision"], t["surface"]) == (age_group, vision, surface):
            return ReferenceTable.from_dict(t)
    raise ValueError(f"no built-in reference for age group {age_group!r}, vision {vision!r}, surface {surface!r}; "
                     f"known: {[(t['age_group'], t['vision'], t['surface']) for t in tables]}")


@dataclass(frozen=True)
class Comparison:
    """One measure of the model against a group."""

    name: str
    label: str
    unit: str
    model: float
    reference: ReferenceRange | None
    within: bool | None  # None where not comparable
    note: str = ""
    counted: bool = False  # comparable, and the group has a range (within is then a verdict if the model stood)


def compare(model_values: dict[str, float], table: ReferenceTable) -> list[Comparison]:
    """Model value, group percentiles and within-range verdict for every measure in MEASURES."""
    out = []
    for name, (label, unit, comparable, note) in MEASURES.items():
        ref = table.ranges.get(name)
        value = model_values.get(name, float("nan"))
        within = None
        if name in TWO_AXIS_MEASURES and model_values.get("two_axes", False):  # a two-axis model: AP and ML
            comparable, note = True, "AP and ML"
        counted = comparable and ref is not None and ref.n_subjects >= 2
        if counted and np.isfinite(value):
            within = bool(ref.p5 <= value <= ref.p95)
        out.append(Comparison(name, label, unit, float(value), ref, within, note, counted))
    return out


@dataclass(frozen=True)
class ModelSway:
    """The model's measures over several closed-loop runs (mean across runs) and its spectrum."""

    values: dict[str, float]
    spectrum: sway.Spectrum  # mean AP PSD across runs
    lowpass_hz: float | None
    t_skip_s: float
    runs: int
    per_run: list[dict[str, float]] = field(repr=False)


def signals_sway(ap_mm: list[np.ndarray], ml_mm: list[np.ndarray | None], fs: float, *,
                 lowpass_hz: float | None, t_skip_s: float) -> ModelSway:
    """Measures comparable to the reference, averaged over runs, of prepared COP signals (mm, one
    per run; the protocol prepares a model's). A run with an ML signal also gives the dataset's
    two-axis measures on AP and ML (dataset_measures), ML RMS, and values["two_axes"] = 1.
    lowpass_hz and t_skip_s record how the signals were prepared."""
    per_run, spectra = [], []
    for x, y in zip(ap_mm, ml_mm):
        values, spectrum = axis_summary(x, fs)
        n = x.size
        if y is not None:
            values.update(dataset_measures(x, y, fs))
            values["ml_rms_mm"] = float(np.std(y))
            values["two_axes"] = 1.0
        else:
            values["resultant_velocity_mm_s"] = values["ap_mean_velocity_mm_s"]
            values["mean_frequency_hz"] = sway.mean_frequency(
                sway.welch_psd(x, fs, nperseg=n // 2, noverlap=n // 4, detrend="constant"))
        per_run.append(values)
        spectra.append(spectrum)
    if not per_run:
        raise ValueError("no signals to measure (did every run fall?)")
    mean = {k: float(np.mean([r[k] for r in per_run])) for k in per_run[0]}
    psd = np.mean([s.psd_mm2_hz for s in spectra], axis=0)
    return ModelSway(mean, sway.Spectrum(spectra[0].f_hz, psd), lowpass_hz, t_skip_s, len(per_run), per_run)
