"""Parkinson's disease: the band measures against Parseval on synthetic signals, the tremor in a
simulated COP, the presets' published changes, the participant's summary against a plain
re-reading of the population table, and the report script end to end."""

import csv
import json
import pathlib

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.studies import parkinson
from pendulum_core.analysis import sway
from pendulum_core.analysis.data import load_hbedb_metadata
from pendulum_core.experiments.configs import load_config
from pendulum_core.paths import study_config

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_band_power_of_a_sine_is_half_its_squared_amplitude():
    fs, n = 100.0, 6000
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    x = 2.0 * np.sin(2 * np.pi * 5.0 * t + 0.3) + 0.05 * rng.standard_normal(n)
    spectrum = sway.welch_psd(x, fs)
    assert parkinson.band_power(spectrum, (4.0, 6.0)) == pytest.approx(2.0 ** 2 / 2, rel=0.03)  # Parseval
    m = parkinson.band_measures(x, fs)
    assert m["ap_tremor_band_fraction"] > 0.97
    slow = 3.0 * np.sin(2 * np.pi * 0.2 * t)
    assert parkinson.band_measures(slow, fs)["ap_power_0_0.5hz_mm2"] == pytest.approx(4.5, rel=0.05)
    assert parkinson.band_measures(slow, fs)["ap_tremor_band_fraction"] < 1e-3


def test_the_tremor_preset_puts_a_peak_at_its_frequency_into_the_cop():
    p = pc.make_params(preset="parkinson_tremor")
    cfg = load_config(study_config("parkinson", "parkinson_tremor.json"))
    ctl = pc.ClassicalController.relative(p, cfg["train"]["reference_kp"], cfg["train"]["reference_kd"])
    tr = pc.simulate(p, policy=ctl, duration=65.0, seed=3)
    assert not tr.terminated
    # 20 samples a cycle: the sampled peak is within cos(pi / 20) of the amplitude.
    assert np.cos(np.pi / 20) * p.tremor_amplitude <= np.abs(tr.tremor).max() <= p.tremor_amplitude
    x = sway.lowpass(tr.cop[500:] * 1e3, tr.fs)
    s = sway.welch_psd(x, tr.fs)
    band = (s.f_hz > 3) & (s.f_hz < 8)
    assert s.f_hz[band][np.argmax(s.psd_mm2_hz[band])] == pytest.approx(p.tremor_frequency, abs=0.1)
    without = pc.make_params(preset="parkinson")
    tr0 = pc.simulate(without, policy=ctl, duration=65.0, seed=3)
    assert np.all(tr0.tremor == 0)
    assert parkinson.band_measures(x, tr.fs)["ap_tremor_band_fraction"] > 50 * parkinson.band_measures(
        sway.lowpass(tr0.cop[500:] * 1e3, tr0.fs), tr0.fs)["ap_tremor_band_fraction"]


def test_presets_change_what_their_sources_say_and_nothing_else():
    healthy = pc.params_to_dict(pc.make_params(preset="young_adult"))
    pd = pc.params_to_dict(pc.make_params(preset="parkinson"))
    changed = {k for k in healthy if healthy[k] != pd[k]}
    assert changed == {"stiffness", "damping", "muscle_time_constant", "tau_max", "sensory_delay", "noise_amplitude"}
    assert pd["stiffness"] / healthy["stiffness"] == pytest.approx(5.07 / 3.51, rel=1e-3)  # Wright et al. 2007
    assert pd["damping"] / healthy["damping"] == pytest.approx(5.07 / 3.51, rel=1e-3)
    assert pd["sensory_delay"] > healthy["sensory_delay"] and pd["muscle_time_constant"] > healthy["muscle_time_constant"]
    tremor = pc.params_to_dict(pc.make_params(preset="parkinson_tremor"))
    assert {k for k in pd if pd[k] != tremor[k]} == {"tremor_amplitude"}  # 5 Hz is also the default
    assert 4.0 <= tremor["tremor_frequency"] <= 6.0  # Jankovic 2008
    for name in ("parkinson", "parkinson_tremor"):
        text = json.loads((ROOT / "configs" / "presets" / f"{name}.json").read_text())["description"]
        assert "Wright et al. 2007" in text or "preset parkinson" in text


def test_participant_summary_matches_a_plain_reading_of_the_table(shared_data):
    path = shared_data / "hbedb" / "BDSinfoCOP.txt"
    table = load_hbedb_metadata(path)
    assert parkinson.parkinson_subjects(table) == [68]
    s = parkinson.participant_summary(table, 68)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    mine = [r for r in rows if r["Subject"] == "68" and r["Vision"] == "Open" and r["Surface"] == "Firm"]
    assert s.n_trials[("Open", "Firm")] == len(mine) == 3
    assert s.person[("Open", "Firm")]["velocity_mm_s"] == pytest.approx(
        10 * np.median([float(r["COPvelo"]) for r in mine]), rel=1e-12)
    old = {}
    for r in rows:
        if r["AgeGroup"] == "Old" and "parkinson" not in r["Illness2"].lower() and r["Vision"] == "Open" \
                and r["Surface"] == "Firm":
            old.setdefault(r["Subject"], []).append(100 * float(r["COParea"]))
    medians = [np.median(v) for v in old.values()]
    assert s.n_group[("Open", "Firm")] == len(medians)
    assert s.group[("Open", "Firm")]["area_mm2"] == pytest.approx(tuple(np.percentile(medians, [5, 50, 95])))


def test_study_runs_for_the_classical_controller(shared_data, tmp_path):
    out = tmp_path / "pd"
    assert parkinson.main(["--data", str(shared_data), "--sweeps", str(tmp_path / "none"), "--seconds", "20",
                           "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "## Classical controller" in report and "## Learned controller" not in report
    assert "Subject 68 (Parkinson's disease)" in report
    data = json.loads((out / "parkinson.json").read_text())
    assert {v["measure"] for v in data["published"]} == {f.measure for f in parkinson.PUBLISHED}
    assert (out / "ratios.png").stat().st_size > 0 and (out / "spectra.png").stat().st_size > 0
