"""Posturography measures of COP/COM sway, exactly as shared/spec/metrics.md defines them.

Every function takes signals in mm and a sampling rate in Hz and returns a frozen
dataclass of floats or numpy arrays; units are in the field names. Nothing here plots."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import integrate, signal, stats

CHI2_95_2DOF = 5.991464547107979  # 95% point of chi-square with 2 dof (2.4478^2)

F_MAX_HZ = 5.0  # upper edge of the spectral band (metrics.md)
BAND_RTOL = 1e-9  # band edges are inclusive to this relative tolerance (far below one Welch bin)


def at_or_below(f_hz, edge_hz: float) -> np.ndarray:
    """f <= edge_hz, inclusive to a relative BAND_RTOL, so that a bin computed as k * fs / nfft
    on an edge (1 Hz, 5 Hz) stays in the band when fs carries rounding from a time column."""
    return np.asarray(f_hz) <= edge_hz * (1.0 + BAND_RTOL)


@dataclass(frozen=True)
class AxisMeasures:
    """Time-domain measures of one axis (metrics.md, "Time domain, one axis")."""

    sd_mm: float
    rms_mm: float
    range_mm: float
    path_length_mm: float
    mean_velocity_mm_s: float


@dataclass(frozen=True)
class PlanarMeasures:
    """Two-axis measures (metrics.md, "Time domain, two axes")."""

    resultant_path_mm: float
    resultant_mean_velocity_mm_s: float
    ellipse_area_mm2: float  # 95% chi-square ellipse


@dataclass(frozen=True)
class Spectrum:
    """One-sided Welch PSD: f_hz (k,), psd_mm2_hz (k,)."""

    f_hz: np.ndarray
    psd_mm2_hz: np.ndarray


@dataclass(frozen=True)
class SpectralMeasures:
    """Frequency-domain measures over 0 < f <= f_max_hz (metrics.md, "Frequency domain"); the
    edges are inclusive to a relative BAND_RTOL."""

    f_peak_hz: float
    f_mean_hz: float
    f50_hz: float
    f80_hz: float
    f95_hz: float
    power_below_1hz: float  # fraction of the band's area at f <= 1 Hz
    f_max_hz: float


def _as_signal(x, name: str = "signal") -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {x.shape}")
    if x.size < 4:
        raise ValueError(f"{name} needs at least 4 samples, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or infinite values")
    return x


def _check_fs(fs: float) -> float:
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"sampling rate fs must be a positive number of Hz, got {fs!r}")
    return float(fs)


def lowpass(x, fs: float, cutoff_hz: float = 10.0, order: int = 4) -> np.ndarray:
    """Zero-lag Butterworth low-pass (filtfilt) of `order`, as applied to the published
    reference recordings (metrics.md, "Preprocessing")."""
    x, fs = _as_signal(x), _check_fs(fs)
    if not 0 < cutoff_hz < fs / 2:
        raise ValueError(f"cutoff_hz must lie in (0, fs/2 = {fs / 2}), got {cutoff_hz}")
    sos = signal.butter(order, cutoff_hz, btype="low", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x)


def axis_measures(x_mm, fs: float) -> AxisMeasures:
    """SD, RMS, range, path length and mean velocity of one axis (mm, Hz)."""
    x, fs = _as_signal(x_mm), _check_fs(fs)
    xc = x - x.mean()
    path = float(np.sum(np.abs(np.diff(x))))
    return AxisMeasures(
        sd_mm=float(np.std(xc)),
        rms_mm=float(np.sqrt(np.mean(xc**2))),
        range_mm=float(x.max() - x.min()),
        path_length_mm=path,
        mean_velocity_mm_s=path / (x.size / fs),
    )


def planar_measures(ap_mm, ml_mm, fs: float) -> PlanarMeasures:
    """Resultant path, resultant mean velocity and 95% ellipse area of AP and ML (mm, Hz)."""
    ap, ml, fs = _as_signal(ap_mm, "ap"), _as_signal(ml_mm, "ml"), _check_fs(fs)
    if ap.size != ml.size:
        raise ValueError(f"ap and ml must have the same length, got {ap.size} and {ml.size}")
    path = float(np.sum(np.hypot(np.diff(ap), np.diff(ml))))
    eig = np.linalg.eigvalsh(np.cov(ap - ap.mean(), ml - ml.mean(), ddof=0))
    area = float(np.pi * CHI2_95_2DOF * np.sqrt(max(eig[0], 0.0) * max(eig[1], 0.0)))
    return PlanarMeasures(path, path / (ap.size / fs), area)


def prediction_ellipse_area(ap, ml, confidence: float = 0.95) -> float:
    """Area of the prediction ellipse that holds a new sample with `confidence`, from the
    F distribution (Schubert & Kirchner 2014; the convention of the HBEDB tables):
    pi * F(2, n-2) * 2 (n-1)(n+1) / (n (n-2)) * sqrt(l1 l2), l = eigenvalues of cov (ddof 1)."""
    ap, ml = _as_signal(ap, "ap"), _as_signal(ml, "ml")
    n = ap.size
    eig = np.linalg.eigvalsh(np.cov(ap - ap.mean(), ml - ml.mean(), ddof=1))
    k = stats.f.ppf(confidence, 2, n - 2) * (n - 1) * 2 * (n + 1) / (n * (n - 2))
    return float(np.pi * k * np.sqrt(max(eig[0], 0.0) * max(eig[1], 0.0)))


def welch_psd(x_mm, fs: float, *, nperseg: int | None = None, noverlap: int | None = None,
              detrend: str = "linear") -> Spectrum:
    """Welch PSD, by default as metrics.md defines it: linear detrend, Hann window of
    nfft = round(N/2), 50% overlap, one-sided density."""
    x, fs = _as_signal(x_mm), _check_fs(fs)
    nfft = int(round(x.size / 2)) if nperseg is None else int(nperseg)
    overlap = nfft // 2 if noverlap is None else int(noverlap)
    f, p = signal.welch(x, fs, window="hann", nperseg=nfft, noverlap=overlap, detrend=detrend)
    return Spectrum(f, p)


def mean_frequency(spectrum: Spectrum, f_max_hz: float | None = None) -> float:
    """Power-weighted mean frequency trapz(f P) / trapz(P) over 0 <= f <= f_max_hz (all by default)."""
    f, p = spectrum.f_hz, spectrum.psd_mm2_hz
    band = np.ones(f.size, dtype=bool) if f_max_hz is None else at_or_below(f, f_max_hz)
    return float(integrate.trapezoid(f[band] * p[band], f[band]) / integrate.trapezoid(p[band], f[band]))


def spectral_measures(spectrum: Spectrum, f_max_hz: float = F_MAX_HZ) -> SpectralMeasures:
    """F_peak, F_mean, F50/F80/F95 and the fraction of power below 1 Hz over 0 < f <= f_max_hz."""
    f, p = spectrum.f_hz, spectrum.psd_mm2_hz
    band = (f > 0) & at_or_below(f, f_max_hz)
    if band.sum() < 2:
        raise ValueError(f"fewer than two PSD frequencies in (0, {f_max_hz}] Hz: the signal is too short")
    fb, pb = f[band], p[band]
    cum = integrate.cumulative_trapezoid(pb, fb, initial=0.0)
    total = cum[-1]
    if not total > 0:
        raise ValueError("the signal has no power in the band")

    def percentile_frequency(q: float) -> float:
        return float(fb[np.argmax(cum >= q * total)])

    below = at_or_below(fb, 1.0)
    return SpectralMeasures(
        f_peak_hz=float(fb[np.argmax(pb)]),
        f_mean_hz=float(integrate.trapezoid(fb * pb, fb) / integrate.trapezoid(pb, fb)),
        f50_hz=percentile_frequency(0.50),
        f80_hz=percentile_frequency(0.80),
        f95_hz=percentile_frequency(0.95),
        power_below_1hz=float(cum[below][-1] / total) if below.any() else 0.0,
        f_max_hz=float(f_max_hz),
    )


@dataclass(frozen=True)
class SwayMeasures:
    """All one-axis measures of a signal, with what was done to it first."""

    time: AxisMeasures
    spectral: SpectralMeasures
    spectrum: Spectrum
    lowpass_hz: float | None  # cutoff of the zero-lag low-pass applied, or None
    t_skip_s: float  # initial transient discarded
    duration_s: float  # length analysed


def sway_measures(
    x_mm, fs: float, *, t_skip_s: float = 0.0, lowpass_hz: float | None = 10.0, f_max_hz: float = F_MAX_HZ
) -> SwayMeasures:
    """Time and frequency measures of one axis after discarding t_skip_s and (by default)
    the 10 Hz zero-lag low-pass of metrics.md. Human trials: t_skip_s = 0; model runs:
    the protocol's T_SKIP_S (experiments.protocol)."""
    x, fs = _as_signal(x_mm), _check_fs(fs)
    skip = int(round(t_skip_s * fs))
    if skip >= x.size - 4:
        raise ValueError(f"t_skip_s = {t_skip_s} s leaves fewer than 4 samples of a {x.size / fs:.2f} s signal")
    x = x[skip:]
    if lowpass_hz is not None:
        x = lowpass(x, fs, lowpass_hz)
    spectrum = welch_psd(x, fs)
    return SwayMeasures(
        time=axis_measures(x, fs),
        spectral=spectral_measures(spectrum, f_max_hz),
        spectrum=spectrum,
        lowpass_hz=lowpass_hz,
        t_skip_s=t_skip_s,
        duration_s=x.size / fs,
    )
