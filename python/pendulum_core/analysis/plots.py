"""Figures for the report. Each function takes analysis results and returns a matplotlib
Figure; nothing here reads or writes files.

The figures are made with the object API (matplotlib.figure.Figure), not pyplot: they need no
backend, `fig.savefig(path)` works headless, and importing this module leaves the backend that
the user (or Gymnasium's render_mode="human") chose alone. To show one interactively, use
pyplot's own figure manager, or save it."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import NullFormatter, ScalarFormatter

from .reference import ReferenceTable
from ..model.simulation import Trajectory
from .sway import F_MAX_HZ, Spectrum, at_or_below, lowpass, spectral_measures

MODEL, HUMAN, PD, BAND = "#1f4e9c", "#c0392b", "#7f8c8d", "#f5b7b1"
plots_cmap = colormaps["turbo"]  # one distinct colour per line where there are many


def sway_traces(model: Trajectory, *, t_skip_s: float, seconds: float = 30.0,
                human_cop_mm: np.ndarray | None = None, human_com_mm: np.ndarray | None = None,
                human_fs: float = 100.0, human_label: str = "") -> Figure:
    """Model COP and COM (mm) over `seconds`, beside a real person's, on one scale (thesis Fig. 5.1, 4.3)."""
    fs = model.fs
    k0, k1 = int(t_skip_s * fs), int((t_skip_s + seconds) * fs)
    t = model.t[k0:k1] - model.t[k0]
    cop = model.cop[k0:k1] * 1e3
    rows = 2 if human_cop_mm is not None else 1
    fig = Figure(figsize=(10, 3.2 * rows))
    axes = fig.subplots(rows, 1, sharex=True, sharey=True, squeeze=False)
    ax = axes[0, 0]
    ax.plot(t, cop - cop.mean(), color=MODEL, alpha=0.25, lw=0.6, label="COP, raw")
    filtered = lowpass(model.cop * 1e3, fs)[k0:k1]
    ax.plot(t, filtered - filtered.mean(), color=MODEL, lw=1.0, label="COP, 10 Hz low-pass")
    com = model.com[k0:k1] * 1e3
    ax.plot(t, com - com.mean(), color="black", lw=1.2, label="COM")
    ax.set_title("Model")
    ax.set_ylabel("AP position (mm)")
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    if human_cop_mm is not None:
        ax = axes[1, 0]
        n = min(int(seconds * human_fs), human_cop_mm.size)
        th = np.arange(n) / human_fs
        ax.plot(th, human_cop_mm[:n] - human_cop_mm[:n].mean(), color=HUMAN, lw=1.0, label="COP (force plate)")
        if human_com_mm is not None:
            m = min(n, human_com_mm.size)
            ax.plot(th[:m], human_com_mm[:m] - human_com_mm[:m].mean(), color="black", lw=1.2,
                    label="COM (motion capture, another person)")
        ax.set_title(f"Real person{': ' + human_label if human_label else ''}")
        ax.set_ylabel("AP position (mm)")
        ax.legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1, 0].set_xlabel("time (s)")
    lim = np.percentile(np.abs(filtered - filtered.mean()), 99.5) * 1.6
    if human_cop_mm is not None:
        lim = max(lim, np.abs(human_cop_mm).max() * 1.2)
    axes[0, 0].set_ylim(-lim, lim)
    fig.tight_layout()
    return fig


def psd_against_reference(model: Spectrum, reference: ReferenceTable, *, pd: Spectrum | None = None,
                          f_max_hz: float = F_MAX_HZ) -> Figure:
    """Model COP PSD against the group's median and 5-95% band; model F50 and F80 marked."""
    fig = Figure(figsize=(8, 4.5))
    ax = fig.subplots()
    spec = reference.spectrum
    if spec is not None:
        band = spec.f_hz > 0
        ax.fill_between(spec.f_hz[band], spec.p5[band], spec.p95[band], color=BAND, alpha=0.6,
                        label=f"{reference.group}: 5-95% ({spec.n_subjects} subjects)")
        ax.plot(spec.f_hz[band], spec.p50[band], color=HUMAN, lw=1.5, label="group median")
    keep = (model.f_hz > 0) & at_or_below(model.f_hz, f_max_hz)
    ax.plot(model.f_hz[keep], model.psd_mm2_hz[keep], color=MODEL, lw=1.5, label="model COP")
    if pd is not None:
        k = (pd.f_hz > 0) & at_or_below(pd.f_hz, f_max_hz)
        ax.plot(pd.f_hz[k], pd.psd_mm2_hz[k], color=PD, lw=1.0, ls="--", label="classical controller")
    m = spectral_measures(model, f_max_hz)
    for f, name in ((m.f50_hz, "F50"), (m.f80_hz, "F80")):
        ax.axvline(f, color=MODEL, ls=":", lw=1)
        ax.text(f, 0.02, f" model {name} {f:.2f} Hz", rotation=90, va="bottom",
                fontsize=8, color=MODEL, transform=ax.get_xaxis_transform())
    ax.set_yscale("log")
    ax.set_xscale("log")
    ax.set_xlim(model.f_hz[1] if model.f_hz.size > 1 else 0.01, f_max_hz)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("AP COP PSD (mm$^2$/Hz)")
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("COP power spectral density (Welch)")
    fig.tight_layout()
    return fig


def torque_and_velocity(model: Trajectory, *, t_skip_s: float, seconds: float = 10.0) -> Figure:
    """Controller and applied torque, and angular velocity, over time (thesis Fig. 5.2, 5.4, 5.5)."""
    fs = model.fs
    k0, k1 = int(t_skip_s * fs), int((t_skip_s + seconds) * fs)
    t = model.t[k0:k1]
    fig = Figure(figsize=(10, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    axes[0].plot(t, model.tau[k0:k1], color=PD, lw=0.6, label="applied torque tau (noisy, filtered)")
    axes[0].plot(t, model.tau_nc[k0:k1], color=MODEL, lw=1.2, label="controller torque tau_nc")
    axes[0].set_ylabel("ankle torque (N m)")
    axes[0].legend(fontsize=8, loc="upper right")
    axes[1].plot(t, model.omega[k0:k1], color="black", lw=1.0)
    axes[1].set_ylabel("angular velocity (rad/s)")
    axes[1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def learning_curves(episodes: list[dict], evals: list[dict], reference: dict | None = None) -> Figure:
    """Episode returns, and per evaluation the survival and the mean cost, against env steps."""
    fig = Figure(figsize=(13, 3.6))
    axes = fig.subplots(1, 3)
    if episodes:
        steps = np.array([e["step"] for e in episodes])
        ret = np.array([e["return"] for e in episodes])
        axes[0].plot(steps, -ret, ".", color=MODEL, ms=3)
        axes[0].set_yscale("log")
    axes[0].set_title("training episodes: cost (-return)")
    if evals:
        steps = np.array([e["step"] for e in evals])
        axes[1].plot(steps, [e["survival"] for e in evals], "o-", color=MODEL)
        axes[2].plot(steps, [e["mean_cost"] for e in evals], "o-", color=MODEL, label="policy")
    if reference:
        axes[2].axhline(reference["mean_cost"], color=PD, ls="--", label="classical reference")
        axes[2].axhline(3 * reference["mean_cost"], color=PD, ls=":", label="3x classical")
    axes[1].set_ylim(-0.05, 1.05)
    axes[1].set_title("evaluation: survival fraction")
    axes[2].set_yscale("log")
    axes[2].set_title("evaluation: mean cost per step")
    axes[2].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("env steps")
    fig.tight_layout()
    return fig


def stability_curves(curves: dict[str, tuple[np.ndarray, np.ndarray]], *, title: str = "") -> Figure:
    """Evaluation cost relative to the PD reference against env steps, one line per run.

    curves: label -> (steps [k], cost_vs_pd [k])."""
    fig = Figure(figsize=(7.5, 3.8))
    ax = fig.subplots()
    for label, (steps, ratio) in curves.items():
        ax.plot(steps, ratio, "o-", ms=3, lw=1.2, label=label)
    ax.axhline(1.0, color=PD, ls="--", lw=1, label="PD reference")
    ax.axhline(3.0, color=PD, ls=":", lw=1, label="3x PD (target)")
    ax.set_yscale("log")
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation cost / PD cost")
    ax.set_title(title or "cost of each evaluation")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    return fig


def fit_convergence(history: list[dict], free_names: list[str], bounds: dict[str, tuple[float, float, bool]]) -> Figure:
    """CMA-ES history: each candidate's distance and the best so far, and each free parameter's
    best-so-far value within its bounds (0 = low, 1 = high; log ranges on a log scale)."""
    fig = Figure(figsize=(11, 4))
    axes = fig.subplots(1, 2)
    d = np.array([row["distance"] for row in history], dtype=float)
    k = np.arange(1, d.size + 1)
    best = np.minimum.accumulate(d)
    axes[0].plot(k, d, ".", ms=2, color=PD, label="candidate")
    axes[0].plot(k, best, color=MODEL, lw=1.5, label="best so far")
    axes[0].set_yscale("log")
    axes[0].set_xlabel("candidates evaluated")
    axes[0].set_ylabel("distance to the person")
    axes[0].legend(fontsize=8)
    at_best = np.array([np.argmin(d[:i + 1]) for i in range(d.size)])
    colours = [plots_cmap(i / max(1, len(free_names) - 1)) for i in range(len(free_names))]
    for name, colour in zip(free_names, colours):
        lo, hi, log = bounds[name]
        v = np.array([history[i][name] for i in at_best], dtype=float)
        u = (np.log(v) - np.log(lo)) / (np.log(hi) - np.log(lo)) if log else (v - lo) / (hi - lo)
        axes[1].plot(k, u, lw=1.2, label=name, color=colour)
    axes[1].set_ylim(-0.05, 1.05)
    axes[1].set_xlabel("candidates evaluated")
    axes[1].set_ylabel("best candidate, fraction of its range")
    axes[1].legend(fontsize=7, ncol=2, loc="best")
    fig.tight_layout()
    return fig


def psd_against_target(model_f_hz: np.ndarray, model_psd: np.ndarray, target_f_hz: np.ndarray,
                       target_psd: np.ndarray, *, target_label: str, trial_psds: list[np.ndarray] = ()) -> Figure:
    """The model's COP PSD (median of its runs) on the person's (median of their trials)."""
    fig = Figure(figsize=(8, 4.5))
    ax = fig.subplots()
    for i, p in enumerate(trial_psds):
        ax.plot(target_f_hz, p, color=HUMAN, lw=0.6, alpha=0.35, label="single trials" if i == 0 else None)
    ax.plot(target_f_hz, target_psd, color=HUMAN, lw=1.6, label=target_label)
    ax.plot(model_f_hz, model_psd, color=MODEL, lw=1.6, label="fitted model")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("AP COP PSD (mm$^2$/Hz)")
    ax.set_title("COP power spectral density (Welch), the band of the distance")
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


SWEEP_FIGURE_MEASURES = ("cost_vs_classical", "survival", "ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz",
                         "ap_power_below_1hz", "n_within")


def sweep_measures(summary, *, measures=SWEEP_FIGURE_MEASURES) -> Figure:
    """Each measure (a row) against each swept parameter (a column), one dot per done point of a
    sweep (experiments.sweep.SweepSummary), the median over the other parameters as a line where
    the parameter takes few values (a grid), and the people's 5th-95th percentile range shaded
    where the reference has one. Numeric parameters that span a factor of 5 or more get a log axis;
    others (strings, booleans) are categories. Parameters with one value get no column."""
    rows = [m for m in measures if m in summary.measures] or list(summary.measures)[:6]
    varied = [k for k, v in summary.params.items() if len(set(v.tolist())) > 1]
    cols = varied or list(summary.params)[:1] or ["point"]
    fig = Figure(figsize=(3.2 * len(cols) + 0.6, 2.1 * max(len(rows), 1) + 0.6), layout="constrained")
    axes = fig.subplots(max(len(rows), 1), len(cols), squeeze=False, sharex="col")
    n = len(summary.ids)
    for j, name in enumerate(cols):
        raw = summary.params.get(name, np.arange(n, dtype=float))
        numeric = raw.dtype != object
        if numeric:
            x = raw.astype(float)
            finite = x[np.isfinite(x)]
            logx = bool(finite.size and finite.min() > 0 and finite.max() >= 5 * finite.min())
        else:
            categories = list(dict.fromkeys(raw))
            x = np.array([categories.index(v) for v in raw], dtype=float)
            logx = False
        levels = np.unique(x[np.isfinite(x)])
        grid = levels.size <= max(10, n // 3)
        for i, m in enumerate(rows):
            ax = axes[i, j]
            y = summary.measures[m]
            if m in summary.healthy:
                lo, hi = summary.healthy[m]
                ax.axhspan(lo, hi, color=BAND, alpha=0.5, lw=0, label="people, p5-p95")
            ax.plot(x, y, "o", color=MODEL, ms=3.5, alpha=0.6)
            if grid:
                medians = [np.nanmedian(y[x == v]) if np.isfinite(y[x == v]).any() else np.nan for v in levels]
                ax.plot(levels, medians, "-", color=MODEL, lw=1.2, label="median")
            finite_y = y[np.isfinite(y)]
            if finite_y.size and finite_y.min() > 0 and finite_y.max() > 30 * finite_y.min():
                ax.set_yscale("log")
            if logx:
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())
            if not numeric:
                ax.set_xticks(range(len(categories)), categories)
            elif logx or grid:  # ticks at the grid's values, or a few spread over a log axis
                ticks = levels if grid else np.geomspace(levels[0], levels[-1], 4)
                ax.set_xticks(ticks, [f"{v:.3g}" for v in ticks])
            if j == 0:
                ax.set_ylabel(summary.labels.get(m, m), fontsize=8)
            if i == len(rows) - 1:
                ax.set_xlabel(summary.labels.get(name, name), fontsize=9)
            ax.tick_params(labelsize=7)
    banded = [i for i, m in enumerate(rows) if m in summary.healthy]
    if banded:
        axes[banded[0], 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Sweep: {n} point{'s' if n != 1 else ''}", fontsize=10)
    return fig


def romberg_quotients(comparison) -> Figure:
    """Eyes-closed / eyes-open quotients (vision.RombergComparison): each subject's as a dot, the
    subjects' interquartile range as a bar with the median, and the model's as a diamond; one
    column per measure, on a log axis around 1."""
    from .reference import MEASURES as LABELS

    data = comparison.data
    names = list(comparison.model)
    fig = Figure(figsize=(2.4 * len(names) + 0.8, 3.2), layout="constrained")
    axes = fig.subplots(1, len(names), squeeze=False)[0]
    for ax, m in zip(axes, names):
        r = data.ratios[m]
        ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
        ax.add_patch(Rectangle((-0.25, data.q25[m]), 0.5, data.q75[m] - data.q25[m], color=BAND, alpha=0.8, lw=0,
                               label="people, IQR"))
        ax.hlines(data.median[m], -0.25, 0.25, color="k", lw=1.5, label="people, median")
        ax.plot(np.linspace(-0.15, 0.15, r.size), r, "o", color="0.35", ms=4, label="one subject")
        ax.plot([0.5], [comparison.model[m]], "D", color=MODEL, ms=8, label="model")
        ax.set_xlim(-0.5, 0.8)
        ax.set_xticks([])
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(ScalarFormatter())
        ax.set_title(LABELS[m][0] if m in LABELS else m, fontsize=9)
    axes[0].set_ylabel("eyes closed / eyes open")
    axes[-1].legend(fontsize=7, loc="best")
    return fig


def measure_ratios(ratios: dict[str, dict[str, float]], *, title: str = "") -> Figure:
    """Grouped bars of ratios to a baseline: ratios[series][measure], log axis, 1 = unchanged."""
    series = list(ratios)
    measures = list(dict.fromkeys(m for s in series for m in ratios[s]))
    fig = Figure(figsize=(1.1 * len(measures) + 2.5, 3.4), layout="constrained")
    ax = fig.subplots()
    width = 0.8 / max(len(series), 1)
    for i, s in enumerate(series):
        x = np.arange(len(measures)) + (i - (len(series) - 1) / 2) * width
        ax.bar(x, [ratios[s].get(m, np.nan) for m in measures], width, label=s, bottom=0)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(measures)), measures, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("ratio to the healthy default")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return fig


def spectra(curves: dict[str, tuple[np.ndarray, np.ndarray]], *, band_hz: tuple[float, float] | None = None,
            f_max_hz: float = F_MAX_HZ * 2, title: str = "") -> Figure:
    """Log-log PSDs up to f_max_hz, curves[label] = (f_hz, psd_mm2_hz), with an optional shaded band."""
    fig = Figure(figsize=(5.5, 3.6), layout="constrained")
    ax = fig.subplots()
    if band_hz:
        ax.axvspan(*band_hz, color=BAND, alpha=0.5, lw=0, label=f"{band_hz[0]:g}-{band_hz[1]:g} Hz")
    for label, (f, p) in curves.items():
        keep = (f > 0) & (f <= f_max_hz)
        ax.loglog(f[keep], p[keep], label=label, lw=1.2)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("AP COP PSD (mm$^2$/Hz)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return fig


def statokinesigram(model_ap_mm: np.ndarray, model_ml_mm: np.ndarray, human_ap_mm: np.ndarray,
                    human_ml_mm: np.ndarray, *, model_label: str = "model", human_label: str = "") -> Figure:
    """COP path, ML against AP (mm, means removed), of a two-axis model run beside a real
    person's trial, on one scale."""
    fig = Figure(figsize=(10, 5))
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    paths = ((model_ap_mm, model_ml_mm, MODEL, f"Model: {model_label}"),
             (human_ap_mm, human_ml_mm, HUMAN, f"Real person{': ' + human_label if human_label else ''}"))
    lim = 0.0
    for ax, (ap, ml, colour, title) in zip(axes, paths):
        ap, ml = np.asarray(ap) - np.mean(ap), np.asarray(ml) - np.mean(ml)
        ax.plot(ml, ap, color=colour, lw=0.6)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("ML COP (mm)")
        ax.set_aspect("equal")
        lim = max(lim, np.abs(ap).max(), np.abs(ml).max())
    axes[0].set_ylabel("AP COP (mm)")
    axes[0].set_xlim(-1.1 * lim, 1.1 * lim)
    axes[0].set_ylim(-1.1 * lim, 1.1 * lim)
    fig.tight_layout()
    return fig


def distance_profiles(profiles, intervals, supports, *, units: dict[str, str] | None = None,
                      title: str = "") -> Figure:
    """One panel per parameter: its profile of the held-out distance (and the search's own, pale),
    its support (the fraction of resampled targets it fits as well as the best model, right axis),
    and the values the data cannot tell from the best (shaded). profiles: experiments.profiles.Profile;
    intervals: the matching Interval; supports: (k,) arrays."""
    n = len(profiles)
    cols = min(3, n)
    rows = -(-n // cols)
    fig = Figure(figsize=(4.2 * cols, 3.0 * rows), layout="constrained")
    for k, (p, iv, sup) in enumerate(zip(profiles, intervals, supports)):
        ax = fig.add_subplot(rows, cols, k + 1)
        ax.axvspan(iv.low, iv.high, color=BAND, alpha=0.6, lw=0)
        ax.plot(p.grid, p.fit_distance, "o-", color=PD, lw=1, ms=3, label="search seeds")
        ax.plot(p.grid, p.distance, "o-", color=MODEL, lw=1.5, ms=4, label="held-out seeds")
        if p.log:
            ax.set_xscale("log")
        ax.set_xlim(p.low, p.high)
        standing = p.distance[p.distance < 100]
        ax.set_ylim(0, 1.1 * float(standing.max()) if standing.size else 1.0)
        unit = (units or {}).get(p.parameter, "")
        ax.set_xlabel(f"{p.parameter}" + (f" ({unit})" if unit else ""))
        ax.set_ylabel("distance")
        right = ax.twinx()
        right.plot(p.grid, sup, "s:", color=HUMAN, lw=1, ms=3, label="support")
        right.set_ylim(0, 1.02)
        if k % cols == cols - 1 or k == n - 1:
            right.set_ylabel("support")
        if k == 0:
            ax.legend(fontsize=7, loc="upper left")
            right.legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig


def conditions_against_population(comparisons: dict) -> Figure:
    """One panel per two-axis measure: for each condition (comparisons[label], population.
    compare_population's), people's 5th-95th percentile as a bar with their median, and the
    model's median over runs as a diamond, on a log axis."""
    labels = list(comparisons)
    rows = [comparisons[c].rows for c in labels]
    fig = Figure(figsize=(3.0 * len(rows[0]) + 0.6, 3.4), layout="constrained")
    axes = fig.subplots(1, len(rows[0]), squeeze=False)[0]
    x = np.arange(len(labels))
    for k, ax in enumerate(axes):
        for i, r in enumerate(row[k] for row in rows):
            ax.add_patch(Rectangle((i - 0.25, r.reference.p5), 0.5, r.reference.p95 - r.reference.p5, color=BAND,
                                   alpha=0.8, lw=0, label="people, p5-p95" if i == 0 else None))
            ax.hlines(r.reference.p50, i - 0.25, i + 0.25, color="k", lw=1.5, label="people, median" if i == 0 else None)
            ax.plot([i], [r.model_median], "D", color=MODEL, ms=7, label="model" if i == 0 else None)
        ax.set_xlim(-0.6, len(labels) - 0.4)
        ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        first = rows[0][k]
        ax.set_title(f"{first.label} ({first.unit})", fontsize=9)
    axes[-1].legend(fontsize=7, loc="best")
    return fig
