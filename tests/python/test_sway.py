"""Sway measures against analytic cases and scipy (shared/spec/metrics.md)."""

import numpy as np
import pytest
from scipy import signal

from pendulum_core.analysis import sway

FS = 100.0


def test_welch_matches_scipy_with_the_stated_settings():
    x = np.cumsum(np.random.default_rng(0).standard_normal(6000)) * 0.1 + np.linspace(0, 3, 6000)
    spec = sway.welch_psd(x, FS)
    nfft = 3000
    f, p = signal.welch(x, FS, window="hann", nperseg=nfft, noverlap=nfft // 2, detrend="linear")
    np.testing.assert_array_equal(spec.f_hz, f)
    np.testing.assert_allclose(spec.psd_mm2_hz, p, rtol=1e-12, atol=0)


def test_sine_gives_its_rms_path_velocity_and_peak():
    amp, f0, seconds = 3.0, 0.5, 60.0
    t = np.arange(int(seconds * FS)) / FS
    x = 7.0 + amp * np.sin(2 * np.pi * f0 * t)
    m = sway.axis_measures(x, FS)
    assert m.rms_mm == pytest.approx(amp / np.sqrt(2), rel=1e-6)
    assert m.sd_mm == pytest.approx(m.rms_mm)
    assert m.range_mm == pytest.approx(2 * amp, rel=1e-4)
    assert m.path_length_mm == pytest.approx(4 * amp * f0 * seconds, rel=1e-3)  # 4A per period
    assert m.mean_velocity_mm_s == pytest.approx(4 * amp * f0, rel=1e-3)
    s = sway.spectral_measures(sway.welch_psd(x, FS))
    assert s.f_peak_hz == pytest.approx(f0)
    assert s.f50_hz == pytest.approx(f0, abs=1 / 30)  # one PSD bin
    assert s.power_below_1hz > 0.99


def test_white_noise_median_frequency_is_a_quarter_of_fs():
    x = np.random.default_rng(1).standard_normal(60000)
    s = sway.spectral_measures(sway.welch_psd(x, FS), f_max_hz=FS / 2)
    assert s.f50_hz == pytest.approx(FS / 4, rel=0.03)
    assert s.f_mean_hz == pytest.approx(FS / 4, rel=0.03)
    assert s.f95_hz == pytest.approx(0.95 * FS / 2, rel=0.03)
    assert s.power_below_1hz == pytest.approx(1 / 50, abs=0.01)


def test_gaussian_ellipse_area():
    cov = np.array([[9.0, 2.0], [2.0, 4.0]])
    x = np.random.default_rng(2).multivariate_normal([0, 0], cov, size=200000)
    m = sway.planar_measures(x[:, 0], x[:, 1], FS)
    assert m.ellipse_area_mm2 == pytest.approx(np.pi * 5.991464547 * np.sqrt(np.linalg.det(cov)), rel=0.01)
    # 95% of the points fall inside the chi-square ellipse
    inside = np.einsum("ij,jk,ik->i", x, np.linalg.inv(np.cov(x.T)), x) <= 5.991464547
    assert inside.mean() == pytest.approx(0.95, abs=0.005)


def test_lowpass_removes_high_frequencies_without_lag():
    t = np.arange(6000) / FS
    slow, fast = np.sin(2 * np.pi * 0.5 * t), np.sin(2 * np.pi * 30 * t)
    y = sway.lowpass(slow + fast, FS)
    core = slice(500, -500)
    np.testing.assert_allclose(y[core], slow[core], atol=2e-3)  # zero phase: no lag at 0.5 Hz
    with pytest.raises(ValueError, match="cutoff_hz"):
        sway.lowpass(slow, FS, cutoff_hz=60)


def test_sway_measures_skip_and_filter_options():
    x = np.random.default_rng(3).standard_normal(3000)
    raw = sway.sway_measures(x, FS, lowpass_hz=None)
    filtered = sway.sway_measures(x, FS)
    assert filtered.lowpass_hz == 10.0 and raw.lowpass_hz is None
    assert filtered.time.mean_velocity_mm_s < 0.5 * raw.time.mean_velocity_mm_s
    skipped = sway.sway_measures(x, FS, t_skip_s=5.0)
    assert skipped.duration_s == pytest.approx(25.0)
    with pytest.raises(ValueError, match="t_skip_s"):
        sway.sway_measures(x, FS, t_skip_s=40.0)
    with pytest.raises(ValueError, match="NaN"):
        sway.axis_measures(np.array([0.0, 1.0, np.nan, 2.0, 3.0]), FS)
    with pytest.raises(ValueError, match="fs"):
        sway.axis_measures(x, 0.0)


def test_one_transient_constant_for_the_model():
    import inspect

    from pendulum_core.analysis import plots
    from pendulum_core.experiments import protocol

    # The protocol's measuring functions default to its one transient; the figures take it from their caller.
    for f in (protocol.cop_mm, protocol.model_sway, protocol.com_rms_mm, protocol.simulate_analysed):
        assert inspect.signature(f).parameters["t_skip_s"].default is protocol.T_SKIP_S, f.__name__
    for f in (plots.sway_traces, plots.torque_and_velocity):
        assert inspect.signature(f).parameters["t_skip_s"].default is inspect.Parameter.empty, f.__name__
    assert protocol.DEFAULT.t_skip_s == protocol.T_SKIP_S
