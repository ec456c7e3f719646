"""The model-to-person distance: hand-computed cases, the shared preprocessing, and targets
that are medians of the real trials."""

import numpy as np
import pytest
import scipy.signal

import pendulum_core as pc
from pendulum_core.analysis import distance as dist
from pendulum_core.analysis.data import hbedb_trial_files, load_hbedb_metadata, load_hbedb_trial
from pendulum_core.experiments import protocol


def _profile(scale_values=1.0, scale_psd=1.0, **overrides):
    values = {"ap_rms_mm": 3.0, "ap_mean_velocity_mm_s": 5.0, "ap_f50_hz": 0.2, "ap_f80_hz": 0.5, "ap_f95_hz": 1.0,
              "ap_power_below_1hz": 0.95}
    values = {k: v * scale_values for k, v in values.items()} | overrides
    f = np.linspace(0.05, 5.0, 100)
    return dist.SwayProfile(values, f, scale_psd / (1 + f ** 2))


def test_identical_profiles_are_at_zero():
    d = dist.distance(_profile(), _profile())
    assert d.total == 0.0 and set(d.terms) == {*dist.MEASURES, "psd"}


def test_hand_computed_log_ratios():
    # Each of the six measures twice the target, the PSD four times: 6 ln2^2 + (ln 4)^2 = 10 ln2^2.
    d = dist.distance(_profile(2.0, 4.0), _profile())
    assert d.total == pytest.approx(10 * np.log(2) ** 2, rel=1e-12)
    # Halving is as far as doubling.
    assert dist.distance(_profile(0.5, 0.25), _profile()).total == pytest.approx(d.total, rel=1e-12)
    # One measure off by e: exactly its weight; the sign of the log-ratio says which way.
    target = _profile()
    model = _profile(ap_f50_hz=0.2 * np.e)
    w = dist.Weights(measures={m: (3.0 if m == "ap_f50_hz" else 1.0) for m in dist.MEASURES}, psd=0.5)
    d = dist.distance(model, target, w)
    assert d.total == pytest.approx(3.0) and d.log_ratios["ap_f50_hz"] == pytest.approx(1.0)
    assert dist.distance(_profile(ap_f50_hz=0.2 / np.e), target).log_ratios["ap_f50_hz"] == pytest.approx(-1.0)
    # The PSD term is the mean over bins of the squared log difference.
    f = target.f_hz
    wiggle = np.exp(0.3 * np.sin(f))
    model = dist.SwayProfile(target.values, f, target.psd_mm2_hz * wiggle)
    assert dist.distance(model, target, dist.Weights(psd=2.0)).total == pytest.approx(
        2.0 * np.mean((0.3 * np.sin(f)) ** 2), rel=1e-12)


def test_psd_on_another_grid_is_interpolated_in_log_frequency():
    target = _profile()
    f = np.geomspace(0.04, 6.0, 300)
    model = dist.SwayProfile(target.values, f, 1 / (1 + f ** 2))
    # the same power law on another grid: nearly zero (interpolation error only)
    assert dist.distance(model, target).terms["psd"] < 1e-4


def test_weights_are_checked():
    with pytest.raises(ValueError, match="ap_f51_hz"):
        dist.Weights(measures={"ap_f51_hz": 1.0})
    with pytest.raises(ValueError, match="psd"):
        dist.Weights(psd=-1.0)


def test_model_side_drops_5_s_and_low_passes_like_the_recordings():
    traj = pc.simulate(pc.make_params(preset="delayed"), duration=65.0, seed=3,
                       policy=pc.ClassicalController.relative(pc.make_params(preset="delayed"), 1.36, 0.62))
    got = protocol.run_profile(traj)
    # numpy/scipy by hand: skip 500 samples, mm, 4th-order Butterworth at 10 Hz forwards and backwards.
    x = traj.cop[500:] * 1e3
    b, a = scipy.signal.butter(4, 10.0, fs=100.0)
    x = scipy.signal.filtfilt(b, a, x)
    xc = x - x.mean()
    assert got.values["ap_rms_mm"] == pytest.approx(np.sqrt(np.mean(xc ** 2)), rel=1e-6)
    assert got.values["ap_mean_velocity_mm_s"] == pytest.approx(np.abs(np.diff(x)).sum() / (x.size / 100.0),
                                                                rel=1e-6)
    f, p = scipy.signal.welch(x, 100.0, window="hann", nperseg=3000, noverlap=1500, detrend="linear")
    band = (f >= 0.05) & (f <= 5.0 + 1e-9)
    np.testing.assert_allclose(got.f_hz, f[band])
    np.testing.assert_allclose(got.psd_mm2_hz, p[band], rtol=1e-6)
    # 60 s analysed: the same bins as a 60 s recording.
    assert got.f_hz.size == 149


def test_subject_target_is_the_median_of_their_trials(shared_data):
    target = dist.subject_target(shared_data, 3)
    table = load_hbedb_metadata(shared_data / "hbedb" / "trials.csv")
    trials = [t for t in (load_hbedb_trial(p, table) for p in hbedb_trial_files(shared_data))
              if t.subject == 3 and t.vision == "Open"]
    assert len(trials) == 3 and target.trials == tuple(t.name for t in trials)
    rms = [np.std(t.ap_mm) for t in trials]  # unfiltered: the recordings are used as published
    assert target.profile.values["ap_rms_mm"] == pytest.approx(np.median(rms), rel=1e-9)
    psds = [scipy.signal.welch(t.ap_mm, 100.0, nperseg=3000, noverlap=1500, detrend="linear")[1] for t in trials]
    f = scipy.signal.welch(trials[0].ap_mm, 100.0, nperseg=3000)[0]
    band = (f >= 0.05) & (f <= 5.0 + 1e-9)
    np.testing.assert_allclose(target.profile.psd_mm2_hz, np.median(psds, axis=0)[band], rtol=1e-9)
    # A person's own trial is closer to their median than another subject's median is.
    own = dist.distance(dist.trial_profile(trials[0]), target.profile).total
    other = dist.distance(dist.subject_target(shared_data, 2).profile, target.profile).total
    assert own < other


def test_group_target_is_the_median_over_subjects_of_subject_medians(shared_data):
    group = dist.group_target(shared_data, age_group="Young")
    assert group.subjects == (1, 2, 3, 5, 6, 7, 8, 9, 10) and len(group.trials) == 27
    per_subject = [dist.subject_target(shared_data, s).profile.values["ap_mean_velocity_mm_s"] for s in group.subjects]
    assert group.profile.values["ap_mean_velocity_mm_s"] == pytest.approx(np.median(per_subject), rel=1e-12)
    closed = dist.parse_target("group:Young:Closed", shared_data)
    assert closed.profile.values["ap_rms_mm"] > group.profile.values["ap_rms_mm"]  # Romberg: more sway


def test_bad_targets_name_the_problem(shared_data):
    with pytest.raises(ValueError, match="subject 42"):
        dist.subject_target(shared_data, 42)
    with pytest.raises(ValueError, match="expected subject:N"):
        dist.parse_target("person:3", shared_data)
