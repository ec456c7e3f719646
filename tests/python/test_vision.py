"""Eyes open and eyes closed: the data's Romberg quotients recomputed from the raw trials, the
comparison's rules on hand-made numbers, the presets' direction, and the joint fit's distance."""

import json
import math
import pathlib

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.analysis import distance as dist
from pendulum_core.experiments import fit
from pendulum_core.analysis import romberg as vision
from pendulum_core.experiments import protocol
from pendulum_core.experiments.configs import load_config
from pendulum_core.experiments.runs import reference_controller
from pendulum_core.paths import study_config

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_data_quotients_are_each_subjects_closed_over_open_median(shared_data):
    data = vision.subject_romberg(shared_data)
    assert data.subjects == (1, 2, 3, 5, 6, 7, 8, 9, 10)  # the young subjects; 4 is in the old group
    trials = dist.all_trials(shared_data)
    for i, s in enumerate(data.subjects):
        # RMS by metrics.md's definition, and mean velocity = path length / T, in plain numpy.
        def rms(v):
            x = [t.ap_mm - t.ap_mm.mean() for t in trials if t.subject == s and t.vision == v and t.surface == "Firm"]
            return np.median([np.sqrt(np.mean(xi ** 2)) for xi in x])

        def velocity(v):
            ts = [t for t in trials if t.subject == s and t.vision == v and t.surface == "Firm"]
            return np.median([np.abs(np.diff(t.ap_mm)).sum() / (t.ap_mm.size / t.fs_hz) for t in ts])

        assert data.ratios["ap_rms_mm"][i] == pytest.approx(rms("Closed") / rms("Open"), rel=1e-9)
        assert data.ratios["ap_mean_velocity_mm_s"][i] == pytest.approx(velocity("Closed") / velocity("Open"), rel=1e-9)
    r = data.ratios["ap_mean_velocity_mm_s"]
    assert data.median["ap_mean_velocity_mm_s"] == np.median(r)
    assert data.q25["ap_mean_velocity_mm_s"] == np.percentile(r, 25)
    # Closing the eyes speeds the sway up for most of these people (Romberg).
    assert data.median["ap_mean_velocity_mm_s"] > 1 and data.median["ap_f50_hz"] > 1


def test_comparison_rules_on_hand_made_quotients():
    ratios = {"a": np.array([1.1, 1.2, 1.3, 1.4, 1.5]), "b": np.array([0.7, 0.8, 0.9, 1.0, 1.1])}
    data = vision.RombergData((1, 2, 3, 4, 5), ratios, {k: float(np.median(v)) for k, v in ratios.items()},
                              {k: float(np.percentile(v, 25)) for k, v in ratios.items()},
                              {k: float(np.percentile(v, 75)) for k, v in ratios.items()})
    c = vision.compare({"a": 1.25, "b": 1.05}, data)
    assert c.within_iqr == {"a": True, "b": False}  # a: 1.2-1.4; b: 0.8-1.0
    assert c.same_direction == {"a": True, "b": False}  # b's median 0.9 is below 1


VISION_FIELDS = ("sensory_noise_theta", "sensory_noise_omega", "sensory_noise_time_constant", "visual_noise_theta",
                 "visual_noise_omega", "eyes_closed_weight_omega", "eyes_closed")


def test_the_eyes_presets_are_the_young_adult_model_with_a_visual_channel():
    """Only vision was fitted: every other parameter, and the controller, is young_adult's."""
    from pendulum_core.model.params import preset_controller

    young = pc.params_to_dict(pc.make_params(preset="young_adult"))
    for name in ("young_adult_eyes_open", "young_adult_eyes_closed"):
        eyes = pc.params_to_dict(pc.make_params(preset=name))
        assert {k: v for k, v in eyes.items() if k not in VISION_FIELDS} == \
               {k: v for k, v in young.items() if k not in VISION_FIELDS}, name
        assert eyes["visual_noise_theta"] > 0 and eyes["visual_noise_omega"] > 0
        cfg = load_config(study_config("vision", f"{name.removeprefix('young_adult_')}.json"))
        fitted = preset_controller("young_adult")
        assert (cfg["train"]["reference_kp"], cfg["train"]["reference_kd"]) == (fitted["kp"], fitted["kd"])


def test_the_presets_romberg_quotients_against_the_nine_subjects(shared_data):
    """The eyes-open/closed presets' quotients of AP RMS, mean velocity and F50 have the nine
    subjects' direction; RMS's and velocity's lie within their IQR, and F50's (1.20) below it
    (1.40-1.67), between the nine's median (1.50) and the 87 young adults' mean-frequency quotient
    (1.08), as a fit to both puts it. On runs no fit used (seeds 300001.., the vision study's)."""
    open_p = pc.make_params(preset="young_adult_eyes_open")
    closed_p = pc.make_params(preset="young_adult_eyes_closed")
    assert not open_p.eyes_closed and closed_p.eyes_closed
    # The presets differ only in the eyes.
    assert {k: v for k, v in pc.params_to_dict(open_p).items() if k != "eyes_closed"} == \
           {k: v for k, v in pc.params_to_dict(closed_p).items() if k != "eyes_closed"}
    cfg = load_config(study_config("vision", "eyes_open.json"))
    profiles = {}
    for name, p in (("open", open_p), ("closed", closed_p)):
        ctl = pc.ClassicalController.relative(p, cfg["train"]["reference_kp"], cfg["train"]["reference_kd"])
        # 1000 runs: F50 moves in 1/60 Hz bins, and the median of fewer runs may sit a bin away.
        runs = [pc.simulate(p, policy=ctl, duration=65.0, seed=s) for s in range(300001, 301001)]
        assert not any(t.terminated for t in runs)
        profiles[name] = protocol.median_profile(runs)
    comparison = vision.compare(vision.model_romberg(profiles["open"], profiles["closed"]),
                                vision.subject_romberg(shared_data))
    assert all(comparison.same_direction.values()), comparison.model
    assert comparison.within_iqr == {"ap_rms_mm": True, "ap_mean_velocity_mm_s": True, "ap_f50_hz": False}, \
        (comparison.model, comparison.data.q25, comparison.data.q75)
    assert 1.08 < comparison.model["ap_f50_hz"] < comparison.data.median["ap_f50_hz"]


def test_the_two_axis_eyes_model_has_the_population_tables_quotients(shared_data):
    """Through the two-axis model (young_adult_2d with the presets' vision), measured the dataset's
    way, the eyes-closed/open quotients of ellipse area, resultant velocity and mean frequency lie
    within the interquartile range of the 87 young adults' own quotients (each subject's median
    over their trials in each condition; BDSinfoCOP.txt re-read here with numpy)."""
    from pendulum_core.analysis.data import load_hbedb_metadata
    from pendulum_core.analysis import population

    table = load_hbedb_metadata(shared_data / "hbedb" / "BDSinfoCOP.txt")
    both = [int(s) for s in np.unique(table.subject[table.select(age_group="Young", vision="Open", surface="Firm")])
            if np.any(table.select(age_group="Young", vision="Closed", surface="Firm") & (table.subject == s))]
    assert len(both) == 87
    opened = population.per_subject_values(table, both, "Open")
    closed = population.per_subject_values(table, both, "Closed")
    eyes = pc.params_to_dict(pc.make_params(preset="young_adult_eyes_open"))
    base = load_config(study_config("two_axes", "default_2d.json"))
    measured = {}
    for label, shut in (("open", False), ("closed", True)):
        p = pc.params_from_dict({**base["env"], **{k: eyes[k] for k in VISION_FIELDS}, "eyes_closed": shut})
        ctl = reference_controller(base, p)
        runs = [pc.simulate(p, policy=ctl, duration=65.0, seed=s) for s in range(300001, 300301)]
        assert not any(t.terminated for t in runs)
        per_run = [protocol.two_axis_measures(t) for t in runs]
        measured[label] = {m: np.median([r[m] for r in per_run]) for m in opened}
    for m in opened:
        q = closed[m] / opened[m]
        q25, q75 = np.percentile(q[np.isfinite(q)], [25, 75])
        model = measured["closed"][m] / measured["open"][m]
        assert q25 <= model <= q75, (m, model, q25, q75)
        assert model > 1  # people's median quotient of each is above 1 (1.16, 1.10, 1.08)


def _profile(scale: float) -> dist.SwayProfile:
    f = np.linspace(0.05, 5, 20)
    return dist.SwayProfile({m: scale for m in dist.MEASURES}, f, np.ones_like(f) * scale)


def test_a_joint_fit_sums_the_conditions_and_adds_the_quotient_terms():
    base = {"env": {"preset": "young_adult_eyes_open"}, "train": {"reference_kp": 1.67, "reference_kd": 0.55}}
    free = (fit.FreeParameter("kp", 1.0, 3.0),)
    open_t, closed_t = _profile(3.0), _profile(4.0)
    seeds = (1, 2)
    single = fit.Problem("classical", base, free, open_t, seeds=seeds, seconds=20.0)
    closed = fit.Problem("classical", {**base, "env": {**base["env"], "eyes_closed": True}}, free, closed_t,
                         seeds=seeds, seconds=20.0)
    joint = fit.Problem("classical", base, free, open_t, seeds=seeds, seconds=20.0,
                        also=(fit.Condition("closed", {"eyes_closed": True}, closed_t),),
                        quotients={"ap_mean_velocity_mm_s": 1.2}, quotient_weight=2.0)
    x = [0.3]
    a, b, j = single.evaluate(x), closed.evaluate(x), joint.evaluate(x)
    q = 2.0 * math.log(b.values["ap_mean_velocity_mm_s"] / a.values["ap_mean_velocity_mm_s"] / 1.2) ** 2
    assert j.terms["quotient:ap_mean_velocity_mm_s"] == pytest.approx(q, rel=1e-12)
    assert j.distance == pytest.approx(a.distance + b.distance + q, rel=1e-12)
    assert j.values["closed:ap_rms_mm"] == b.values["ap_rms_mm"] and j.terms["psd"] == a.terms["psd"]


def test_fit_command_fits_eyes_open_and_closed_jointly(shared_data, tmp_path):
    out = tmp_path / "joint"
    rc = fit.main(["--target", "group:Young:Open", "--target", "group:Young:Closed", "--no-ray", "--runs", "1",
                   "--seconds", "20", "--max-evals", "6", "--popsize", "6", "--data", str(shared_data),
                   "--out", str(out)])
    assert rc == 0
    summary = json.loads((out / "fit.json").read_text())
    assert [a["label"] for a in summary["also"]] == ["closed"] and summary["also"][0]["env"] == {"eyes_closed": True, "on_foam": False}
    assert {p["name"] for p in summary["free"]} >= {"visual_noise_theta", "visual_noise_omega",
                                                    "sensory_noise_time_constant"}
    assert set(summary["terms"]) >= {"psd", "closed:psd", "quotient:ap_f50_hz"}
    assert summary["distance"] == pytest.approx(sum(summary["terms"].values()), rel=1e-9)
    assert json.loads((out / "best_config.json").read_text())["env"]["eyes_closed"] is False


def test_vision_study_writes_the_quotient_table(shared_data, tmp_path, capsys):
    from pendulum_core.studies import vision as study

    out = tmp_path / "vision"
    data_args = ["--data", str(shared_data)]
    weight = pc.make_params(preset="young_adult_eyes_closed").eyes_closed_weight_omega
    assert study.main(data_args + ["--runs", "2", "--seconds", "20", "--out", str(out), "--sweeps", str(tmp_path),
                                   "--weight-scan", f"{weight!r},1", "--sets", "2", "--scan-runs", "2",
                                   "--scan-seed-start", "300001", "--senses-runs", "3"]) == 0
    data = json.loads((out / "romberg.json").read_text())
    assert list(data["conditions"]) == [study.condition_label(v, s) for v, s in study.CONDITIONS]
    for c in data["conditions"].values():  # within is the model's median inside people's p5-p95
        assert all(c["within"][m] == (c["people"][m][0] <= c["model"][m] <= c["people"][m][2]) for m in c["model"])
    assert set(data["model"]) == set(vision.ROMBERG_MEASURES)
    for m, q in data["model"].items():  # the quotient is the two conditions' values' ratio
        assert q == pytest.approx(data["model_values"]["closed"][m] / data["model_values"]["open"][m])
        assert data["within_iqr"][m] == (data["people"]["q25"][m] <= q <= data["people"]["q75"][m])
    report = (out / "report.md").read_text()
    assert "| AP F50 (Hz) |" in report and (out / "romberg.png").stat().st_size > 0
    assert "## Four conditions: eyes and surface" in report and (out / "conditions.png").stat().st_size > 0
    assert "| foam (86 subjects) |" in report  # the quotients over the subjects with both foam conditions
    # The scan's first set is the table's runs: at the preset's own weight it gives the same quotients.
    rows = {line.split(" | ")[0]: line.split(" | ")[1:] for line in report.splitlines() if line.startswith("| 1 |")
            or line.startswith(f"| {weight:g} |")}
    assert rows[f"| {weight:g}"][0] == " / ".join(f"{data['model'][m]:.2f}" for m in vision.ROMBERG_MEASURES)
    assert len(rows) == 2 and all(len(cells) == 3 for cells in rows.values())  # 2 sets, then the count
    assert data["weight_scan"]["quotients"][f"{weight:g}"][0] == pytest.approx(data["model"], rel=1e-12)
    for wrong, option in ((["--weight-scan", "0.8,0"], "--weight-scan"), (["--sets", "3"], "--sets")):
        with pytest.raises(SystemExit) as stop:
            study.main(data_args + wrong + ["--out", str(tmp_path / "bad")])
        assert stop.value.code == 2 and option in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_on_foam_closing_the_eyes_matters_more_than_on_firm_ground():
    """The foam's noise degrades only the non-visual channel, and inverse-variance fusion caps the
    fused noise at vision's: on foam both conditions sway more, the eyes closed more so, and the
    eyes-closed/open quotient of resultant velocity and ellipse area is larger than on firm ground
    (the population table's direction: 1.32 and 1.13 on foam, 1.03 and 1.10 on firm ground).
    Vision's and the foam's noise here are assumed (3e-3 and 5e-3, rad and rad/s), not fitted."""
    eyes = pc.params_to_dict(pc.make_params(preset="young_adult_eyes_open"))
    base = load_config(study_config("two_axes", "default_2d.json"))
    assumed = {"visual_noise_theta": 3e-3, "visual_noise_omega": 3e-3,
               **{f"{axis}foam_noise_{x}": 5e-3 for axis in ("", "ml_") for x in ("theta", "omega")}}
    measured = {}
    for surface in ("Firm", "Foam"):
        for shut in (False, True):
            p = pc.params_from_dict({**base["env"], **{k: eyes[k] for k in VISION_FIELDS}, **assumed,
                                     **fit.condition_env("Closed" if shut else "Open", surface)})
            ctl = reference_controller(base, p)
            runs = [pc.simulate(p, policy=ctl, duration=65.0, seed=s) for s in range(300001, 300101)]
            assert not any(t.terminated for t in runs)
            per_run = [protocol.two_axis_measures(t) for t in runs]
            measured[surface, shut] = {m: np.median([r[m] for r in per_run])
                                       for m in ("resultant_velocity_mm_s", "ellipse_area_mm2")}
    for m in ("resultant_velocity_mm_s", "ellipse_area_mm2"):
        for shut in (False, True):
            assert measured["Foam", shut][m] > 1.2 * measured["Firm", shut][m], (m, shut)
        firm = measured["Firm", True][m] / measured["Firm", False][m]
        on_foam = measured["Foam", True][m] / measured["Foam", False][m]
        assert on_foam > 1.2 * firm, (m, firm, on_foam)


def test_the_senses_model_sways_like_young_adults_in_all_four_conditions(shared_data):
    """The shipped two-axis senses model (configs/studies/vision/senses_2d.json, fitted to the
    population table's four conditions on seeds 1-10), on 100 runs per condition that the fit never
    used: its median ellipse area, resultant velocity and mean frequency lie within the young
    adults' 5th-95th percentiles (of each subject's median over their trials) in every condition;
    foam raises the area and the velocity in both eye conditions, and closing the eyes raises them
    on both surfaces, as people's median quotients do (the size of the foam's quotients is not
    reached: docs/results/vision.md)."""
    from pendulum_core.analysis.data import load_hbedb_metadata
    from pendulum_core.analysis import population
    from pendulum_core.studies import vision as study

    table = load_hbedb_metadata(shared_data / "hbedb" / "BDSinfoCOP.txt")
    cfg = load_config(study_config("vision", "senses_2d.json"))
    got = study.senses_comparisons(cfg, table, seeds=range(300001, 300101), seconds=60.0)
    assert list(got) == [study.condition_label(v, s) for v, s in study.CONDITIONS]
    for (vision_, surface), c in zip(study.CONDITIONS, got.values()):
        subjects = np.unique(table.subject[table.select(age_group="Young", vision=vision_, surface=surface)])
        people = population.per_subject_values(table, list(subjects), vision_, surface)
        for r in c.rows:
            p5, p95 = np.percentile(people[r.name][np.isfinite(people[r.name])], [5, 95])
            assert r.reference.p5 == pytest.approx(p5) and r.reference.p95 == pytest.approx(p95)
            assert p5 <= r.model_median <= p95, (vision_, surface, r.name, r.model_median, p5, p95)
    model = {k: {r.name: r.model_median for r in c.rows} for k, c in got.items()}
    for m in ("resultant_velocity_mm_s", "ellipse_area_mm2"):
        for surface in ("Firm", "Foam"):
            assert population.surface_quotients(table, "Young", surface).median[m] > 1
            key = surface.lower()
            assert model[f"eyes closed, {key}"][m] > model[f"eyes open, {key}"][m], (m, surface)
        for eyes in ("open", "closed"):
            assert model[f"eyes {eyes}, foam"][m] > 2 * model[f"eyes {eyes}, firm"][m], (m, eyes)


def test_surface_quotients_are_each_subjects_closed_over_open_median_on_that_surface(shared_data):
    """surface_quotients against a re-reading of BDSinfoCOP.txt with the csv module: per subject,
    the median resultant velocity over their trials with the eyes closed over that with the eyes
    open, on foam, over the young subjects with both (one has no eyes-closed foam trial)."""
    import csv
    from collections import defaultdict
    from pendulum_core.analysis.data import load_hbedb_metadata
    from pendulum_core.analysis import population

    trials = defaultdict(list)
    with open(shared_data / "hbedb" / "BDSinfoCOP.txt", newline="") as f:
        for row in csv.DictReader(f, delimiter="\t"):
            if row["AgeGroup"] == "Young" and row["Surface"] == "Foam" and row["COPvelo"] not in ("", "NaN", "nan"):
                trials[row["Subject"], row["Vision"]].append(float(row["COPvelo"]))
    both = sorted({s for s, v in trials if v == "Open"} & {s for s, v in trials if v == "Closed"})
    q = np.array([np.median(trials[s, "Closed"]) / np.median(trials[s, "Open"]) for s in both])
    got = population.surface_quotients(load_hbedb_metadata(shared_data / "hbedb" / "BDSinfoCOP.txt"), "Young", "Foam")
    assert got.subjects == len(both) == 86
    assert got.median["resultant_velocity_mm_s"] == pytest.approx(np.median(q), rel=1e-9)
    assert got.q25["resultant_velocity_mm_s"] == pytest.approx(np.percentile(q, 25), rel=1e-9)
