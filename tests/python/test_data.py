"""Loaders and reference ranges against the real recordings in ../shared/data."""

import gzip

import numpy as np
import pytest

from pendulum_core.analysis import sway
from pendulum_core.analysis.data import (DataError, hbedb_trial_files, load_com_trajectory, load_hbedb_metadata,
                                load_hbedb_trial)
from pendulum_core.analysis.reference import builtin_reference, compare, hbedb_measures, reference_ranges

HEADER = "Time[s]\tFx[N]\tFy[N]\tFz[N]\tMx[Nm]\tMy[Nm]\tMz[Nm]\tCOPx[cm]\tCOPy[cm]\n"


def write_trial(path, rows=600, header=HEADER, time=None, cop=None, compress=False):
    t = np.arange(1, rows + 1) * 0.01 if time is None else time
    x = np.sin(t) if cop is None else cop
    text = header + "".join(f"{a:.3f}\t0\t0\t500\t0\t0\t0\t{b:.6f}\t{0.5 * b:.6f}\n" for a, b in zip(t, x))
    data = text.encode()
    path.write_bytes(gzip.compress(data) if compress else data)
    return path


def test_dataset_values_reproduced_the_dataset_way(shared_data):
    table = load_hbedb_metadata(shared_data / "hbedb" / "trials.csv")
    files = hbedb_trial_files(shared_data)
    assert len(files) == 60
    for path in files:
        trial = load_hbedb_trial(path, table)
        i = np.flatnonzero(table.trial == trial.name)[0]
        ours = hbedb_measures(trial)
        assert ours["ellipse_area_mm2"] == pytest.approx(table.cop_area_cm2[i] * 100, rel=1e-9), trial.name
        assert ours["resultant_velocity_mm_s"] == pytest.approx(table.cop_velocity_cm_s[i] * 10, rel=1e-9)
        assert ours["mean_frequency_hz"] == pytest.approx(table.cop_mean_frequency_hz[i], rel=1e-9)


def test_trial_loader_returns_mm_fs_and_condition(shared_data):
    table = load_hbedb_metadata(shared_data / "hbedb" / "BDSinfoCOP.txt")
    assert table.trial.size == 1930
    assert np.unique(table.subject[table.age_group == "Young"]).size == 87
    assert np.unique(table.subject[table.age_group == "Old"]).size == 76
    trial = load_hbedb_trial(shared_data / "hbedb" / "trials" / "BDS00001.txt.gz", table)
    assert trial.fs_hz == pytest.approx(100.0)
    assert trial.ap_mm.size == 6000 and abs(trial.ap_mm.mean()) < 1e-9
    assert (trial.subject, trial.vision, trial.surface, trial.age_group) == (1, "Open", "Firm", "Young")
    assert 1.0 < sway.axis_measures(trial.ap_mm, 100).rms_mm < 10.0  # millimetres of sway


def test_com_trajectory(shared_data):
    com = load_com_trajectory(shared_data / "com" / "postureData.txt.gz")
    assert com.fs_hz == 100.0
    assert np.sqrt(np.mean(com.ap_mm**2)) == pytest.approx(4.4, abs=0.05)
    assert np.sqrt(np.mean(com.ml_mm**2)) == pytest.approx(2.3, abs=0.05)


def test_plain_and_gzipped_trials_read_the_same(tmp_path):
    a = load_hbedb_trial(write_trial(tmp_path / "BDS1.txt"))
    b = load_hbedb_trial(write_trial(tmp_path / "BDS1.txt.gz", compress=True))
    np.testing.assert_array_equal(a.ap_mm, b.ap_mm)
    np.testing.assert_allclose(a.ml_mm, 0.5 * a.ap_mm, atol=1e-5)


@pytest.mark.parametrize("case, message", [
    ("missing_column", "missing column"),
    ("few_rows", "data rows"),
    ("nonuniform", "not uniform"),
    ("nan", "NaN"),
    ("bad_gzip", "unreadable gzip"),
    ("text", "not a number"),
    ("absent", "cannot be read"),
])
def test_malformed_trials_name_file_and_problem(tmp_path, case, message):
    path = tmp_path / "BDS9.txt"
    if case == "missing_column":
        write_trial(path, header=HEADER.replace("COPy[cm]", "COPz[cm]"))
    elif case == "few_rows":
        write_trial(path, rows=50)
    elif case == "nonuniform":
        t = np.arange(1, 601) * 0.01
        t[300:] += 0.05
        write_trial(path, time=t)
    elif case == "nan":
        x = np.sin(np.arange(600) * 0.01)
        x[10] = np.nan
        write_trial(path, cop=x)
    elif case == "bad_gzip":
        path = tmp_path / "BDS9.txt.gz"
        path.write_bytes(gzip.compress(HEADER.encode() * 100)[:40])
    elif case == "text":
        write_trial(path)
        lines = path.read_text().splitlines()
        fields = lines[5].split("\t")
        fields[7] = "heavy"  # the COPx cell of data row 5
        lines[5] = "\t".join(fields)
        path.write_text("\n".join(lines) + "\n")
    elif case == "absent":
        path = tmp_path / "nothing.txt"
    with pytest.raises(DataError, match=message) as err:
        load_hbedb_trial(path)
    assert str(path) in str(err.value)


def test_builtin_reference_table_is_what_the_data_give(shared_data):
    fresh = reference_ranges(shared_data)
    packaged = builtin_reference()
    assert packaged.ranges.keys() == fresh.ranges.keys()
    for name, r in fresh.ranges.items():
        p = packaged.ranges[name]
        assert (p.p5, p.p50, p.p95, p.n_subjects) == pytest.approx((r.p5, r.p50, r.p95, r.n_subjects), rel=1e-9)
    np.testing.assert_allclose(packaged.spectrum.p50, fresh.spectrum.p50, rtol=1e-9)
    assert "Santos" in packaged.citation and "PeerJ" in packaged.citation


def test_reference_ranges_match_the_data_readme(shared_data):
    t = reference_ranges(shared_data)
    assert t.ranges["ellipse_area_mm2"].n_subjects == 87
    assert t.ranges["ellipse_area_mm2"].p50 == pytest.approx(195, rel=0.05)  # "median 195 mm^2"
    assert 5 < t.ranges["resultant_velocity_mm_s"].p50 < 14
    assert 0.1 < t.ranges["ap_f50_hz"].p50 < 0.25 and 0.5 < t.ranges["ap_f95_hz"].p50 < 1.3
    assert 2.5 < t.ranges["ap_rms_mm"].p50 < 6


def test_compare_gives_verdicts():
    table = builtin_reference()
    inside = {k: r.p50 for k, r in table.ranges.items()}
    rows = {c.name: c for c in compare(inside, table)}
    assert rows["ap_rms_mm"].within is True
    assert rows["ellipse_area_mm2"].within is None  # not comparable for a one-axis model
    outside = dict(inside, ap_mean_velocity_mm_s=110.0)
    assert {c.name: c for c in compare(outside, table)}["ap_mean_velocity_mm_s"].within is False
    # What is counted is what can be judged: a one-axis model's AP measures; a two-axis model's
    # also the measures of AP and ML together.
    from pendulum_core.analysis.reference import MEASURES, TWO_AXIS_MEASURES
    one_axis = {n for n, (_, _, comparable, _) in MEASURES.items()
                if comparable and n in table.ranges and table.ranges[n].n_subjects >= 2}
    assert {c.name for c in rows.values() if c.counted} == one_axis
    assert {c.name for c in rows.values() if c.within is not None} <= one_axis
    two = {c.name: c for c in compare(dict(inside, two_axes=1.0), table)}
    assert {n for n, c in two.items() if c.counted} == one_axis | set(TWO_AXIS_MEASURES)
    assert all(two[n].within is True for n in TWO_AXIS_MEASURES)
    assert sum(c.within is True for c in two.values()) <= sum(c.counted for c in two.values())


# ---- band edges on human data: the time column's rounding must not move the 1 Hz and 5 Hz bins ----

def band_by_hand(x, fs=100.0):
    """Power below 1 Hz and F_mean over (0, 5] Hz from scipy's Welch at exactly fs, summed here."""
    from scipy import signal

    n = x.size
    nfft = round(n / 2)
    f, p = signal.welch(x, fs, window="hann", nperseg=nfft, noverlap=nfft // 2, detrend="linear")
    df = fs / nfft
    k1, k5 = round(1.0 / df), round(5.0 / df)  # the bins at exactly 1 Hz and 5 Hz
    assert f[k1] == pytest.approx(1.0, rel=1e-12) and f[k5] == pytest.approx(5.0, rel=1e-12)
    fb, pb = f[1:k5 + 1], p[1:k5 + 1]
    area = np.sum((pb[1:] + pb[:-1]) / 2) * df
    below = np.sum((pb[1:k1] + pb[:k1 - 1]) / 2) * df
    fp = fb * pb
    return below / area, np.sum((fp[1:] + fp[:-1]) / 2) * df / area


def test_human_trial_keeps_the_edge_bins(shared_data):
    path = shared_data / "hbedb" / "trials" / "BDS00001.txt.gz"
    raw = np.loadtxt(gzip.open(path, "rt"), skiprows=1)  # read here, not by the loader
    assert 1 / np.median(np.diff(raw[:, 0])) != 100.0  # the rounding this guards against
    ap = raw[:, 7] * 10.0
    ap -= ap.mean()
    below, f_mean = band_by_hand(ap)
    trial = load_hbedb_trial(path)
    assert trial.fs_hz == 100.0  # the nominal rate, exactly
    s = sway.sway_measures(trial.ap_mm, trial.fs_hz, lowpass_hz=None).spectral
    assert s.power_below_1hz == pytest.approx(below, rel=1e-9)
    assert s.f_mean_hz == pytest.approx(f_mean, rel=1e-9)
    # the band comparison itself tolerates the rate that 1/median(diff t) gives
    s = sway.sway_measures(trial.ap_mm, 1 / np.median(np.diff(raw[:, 0])), lowpass_hz=None).spectral
    assert s.power_below_1hz == pytest.approx(below, rel=1e-9)
    assert s.f_mean_hz == pytest.approx(f_mean, rel=1e-9)


def test_synthetic_trial_with_a_rounded_time_column(tmp_path):
    n = 6000
    t = np.arange(1, n + 1) * 0.01  # written as 0.010, 0.020, ... like HBEDB
    cop_cm = 0.3 * np.sin(2 * np.pi * 0.4 * t) + 0.05 * np.random.default_rng(4).standard_normal(n)
    trial = load_hbedb_trial(write_trial(tmp_path / "BDS2.txt", rows=n, time=t, cop=cop_cm))
    assert trial.fs_hz == 100.0
    ap = np.round(cop_cm, 6) * 10.0  # the loader reads what write_trial printed
    below, f_mean = band_by_hand(ap - ap.mean())
    s = sway.sway_measures(trial.ap_mm, trial.fs_hz, lowpass_hz=None).spectral
    assert s.power_below_1hz == pytest.approx(below, rel=1e-9)
    assert s.f_mean_hz == pytest.approx(f_mean, rel=1e-9)


def test_a_clock_off_its_nominal_rate_is_not_rounded(tmp_path):
    t = np.arange(1, 601) / 100.02  # 100.02 Hz, printed to the microsecond
    path = tmp_path / "BDS3.txt"
    write_trial(path, time=t)
    text = path.read_text().splitlines()
    text[1:] = [f"{a:.6f}" + line[line.index("\t"):] for a, line in zip(t, text[1:])]
    path.write_text("\n".join(text) + "\n")
    assert load_hbedb_trial(path).fs_hz == pytest.approx(100.02, rel=1e-6)
