"""Profiles of the fit's distance: the interval read off a profile, the bootstrap threshold, a
profile that finds a known answer, and the study's command."""

import csv
import dataclasses
import io
import json

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.analysis import distance as dist
from pendulum_core.experiments import fit, profiles
from pendulum_core.paths import DATA

needs_data = pytest.mark.skipif(not (DATA / "hbedb").is_dir(), reason="needs ../shared/data/hbedb")


def synthetic(d, grid=None, *, log=False, low=0.0, high=1.0):
    grid = np.linspace(low, high, len(d)) if grid is None else np.asarray(grid)
    return profiles.Profile("x", grid, np.asarray(d, dtype=float), np.asarray(d, dtype=float), low, high, log)


def test_the_interval_is_where_the_support_crosses_its_level():
    x = np.linspace(0.0, 1.0, 11)
    p = synthetic((x - 0.5) ** 2)
    support = np.clip(1 - 5 * np.abs(x - 0.5), 0, 1)  # 0.05 at |x - 0.5| = 0.19
    iv = profiles.interval(p, support)
    assert (iv.low, iv.high, iv.best) == pytest.approx((0.31, 0.69, 0.5))
    assert iv.identified and not iv.open_low and not iv.open_high
    assert iv.text() == "0.31–0.69"


def test_flat_and_one_sided_profiles_say_so():
    flat = profiles.interval(synthetic(np.full(5, 0.3)), np.full(5, 0.4))
    assert not flat.identified and "unidentified" in flat.text()
    rising = profiles.interval(synthetic([0.1, 0.05, 0.1, 0.5, 1.0]), [0.5, 0.6, 0.5, 0.0, 0.0])
    assert rising.identified and rising.open_low and not rising.open_high and rising.text().startswith("at most")
    assert rising.best == 0.25  # the least distance among the supported values
    # No grid value supported (the best model lies between grid values): bracketed by the
    # neighbours of the profile's lowest point, wherever that is.
    nowhere = profiles.interval(synthetic([0.3, 0.2, 0.3]), [0.0, 0.01, 0.0])
    assert (nowhere.low, nowhere.best, nowhere.high) == (0.0, 0.5, 1.0) and nowhere.coarse and nowhere.identified
    off_grid = profiles.interval(synthetic([6.9, 4.6, 2.5, 2.8, 12.7]), np.zeros(5))
    assert (off_grid.low, off_grid.best, off_grid.high) == (0.25, 0.5, 0.75)
    assert "narrower than the grid" in off_grid.text()


def test_a_log_parameter_is_interpolated_on_its_log_scale():
    grid = np.geomspace(1.0, 100.0, 3)  # 1, 10, 100
    iv = profiles.interval(synthetic([1.0, 0.0, 1.0], grid, log=True, low=1.0, high=100.0), [0.0, 0.1, 0.0])
    assert (iv.low, iv.high) == pytest.approx((10 ** 0.5, 10 ** 1.5))


def test_a_known_model_joins_the_profile_in_grid_order_and_the_closer_of_two_at_one_value_is_kept():
    """The fitted preset is a point of each profile: a coarse grid's refits can miss its valley,
    and its interval must then still reach it (its own support decides)."""
    p = profiles.Profile("x", np.array([0.0, 0.5, 1.0]), np.array([1.0, 0.2, 3.0]), np.array([1.0, 0.2, 3.0]), 0.0,
                         1.0, False, ("m0", "m1", "m2"), ("c0", "c1", "c2"))
    q = profiles.with_point(p, 0.99, 0.25, 0.3, "preset", "cp")
    np.testing.assert_array_equal(q.grid, [0.0, 0.5, 0.99, 1.0])
    assert list(q.distance) == [1.0, 0.2, 0.25, 3.0] and q.models[2] == "preset" and q.configs[2] == "cp"
    assert profiles.interval(p, [0.0, 1.0, 0.0]).high == pytest.approx(0.975)  # the grid alone: short of 0.99
    assert profiles.interval(q, [0.0, 1.0, 0.5, 0.0]).high == pytest.approx(0.999)
    assert profiles.with_point(p, 0.5, 0.3, 0.3, "worse", "c").models == p.models  # the refit was closer
    assert profiles.with_point(p, 0.5, 0.1, 0.1, "better", "c").models[1] == "better"


def test_grids_span_the_bounds_on_the_parameters_scale():
    p = fit.FreeParameter("stiffness", 1.0, 1000.0, True)
    np.testing.assert_allclose(profiles.grid_of(p, 4), [1, 10, 100, 1000])
    np.testing.assert_allclose(profiles.grid_of(fit.FreeParameter("sensory_delay", 0.05, 0.3), 6, 0.05, 0.25),
                               [0.05, 0.09, 0.13, 0.17, 0.21, 0.25])


@needs_data
def test_resampled_targets_scatter_around_the_target_and_a_model_supports_itself():
    target = dist.group_target(DATA)
    targets = profiles.bootstrap_targets([("", target, None)], DATA, resamples=60)
    rms = np.array([t.conditions[""].ap.values["ap_rms_mm"] for t in targets])
    assert rms.min() < target.profile.values["ap_rms_mm"] < rms.max() and np.unique(rms).size >= 4  # a median of 9: one of their values
    # The target itself as a model, against itself and against a model twice as large: the target
    # is closer to every resample than the scaled one is, except where a resample itself is far off.
    same = synthetic([0.0])
    itself = profiles.Joint.of(profiles.Measured(target.profile))
    same = profiles.Profile("x", same.grid, same.distance, same.fit_distance, 0.0, 1.0, False, (itself,))
    assert profiles.support(same, itself, targets)[0] == 1.0
    big = profiles.Joint.of(profiles.Measured(dist.SwayProfile(
        {k: 2 * v if k != "ap_power_below_1hz" else v for k, v in target.profile.values.items()},
        target.profile.f_hz, 4 * target.profile.psd_mm2_hz)))
    assert profiles.support(same, big, targets)[0] == 1.0  # the target beats its double on every resample
    scaled = profiles.Profile("x", same.grid, same.distance, same.fit_distance, 0.0, 1.0, False, (big, None))
    assert list(profiles.support(scaled, itself, targets)) == [0.0, 0.0]  # a fallen model: no support
    # One person's target rebuilt from copies of one trial is that trial, whatever the resample.
    one = dist.subject_target(DATA, 1)
    first = one.trials[0]
    copy = dist.Target(one.name, dist.trial_profile(next(t for t in dist.all_trials(DATA) if t.name == first)),
                       (first, first, first), one.subjects)
    assert all(dist.distance(t.conditions[""].ap, copy.profile).total == 0.0
               for t in profiles.bootstrap_targets([("", copy, None)], DATA, resamples=5))


@needs_data
def test_a_two_axis_target_resamples_both_axes_together_and_the_tables_subjects_apart():
    """The ML profile comes from the same draw of subjects as the AP one; the population's
    measures from the table's own subjects, whose median over all of them is the target's."""
    from pendulum_core.analysis.data import load_hbedb_metadata
    from pendulum_core.analysis.population import parse_population_target, per_subject_values

    target = dist.group_target(DATA)
    population = parse_population_target("population:Young", DATA)
    targets = [t.conditions[""] for t in
               profiles.bootstrap_targets([("", target, population)], DATA, resamples=40, ml=True)]
    ap_only = [t.conditions[""] for t in profiles.bootstrap_targets([("", target, None)], DATA, resamples=40)]
    assert [t.ap.values for t in targets] == [t.ap.values for t in ap_only]  # the same draws of the nine
    per_subject = {s: (dist.median_profile([dist.trial_profile(t) for t in dist.all_trials(DATA)
                                            if t.name in target.trials and t.subject == s]).values["ap_rms_mm"],
                       dist.median_profile([dist.trial_profile(t, axis="ml") for t in dist.all_trials(DATA)
                                            if t.name in target.trials and t.subject == s]).values["ap_rms_mm"])
                   for s in target.subjects}
    for t in targets:  # a median of nine of the subjects' pairs, drawn together: both medians of one draw
        ap_rms, ml_rms = t.ap.values["ap_rms_mm"], t.ml.values["ap_rms_mm"]
        assert ap_rms in {a for a, _ in per_subject.values()} and ml_rms in {m for _, m in per_subject.values()}
    table = load_hbedb_metadata(DATA / "hbedb" / "BDSinfoCOP.txt")
    area = per_subject_values(table, population.subjects)["ellipse_area_mm2"]
    assert np.median(area) == pytest.approx(population.values["ellipse_area_mm2"], rel=1e-12)
    drawn = np.array([t.population["ellipse_area_mm2"] for t in targets])
    assert drawn.min() < population.values["ellipse_area_mm2"] < drawn.max()
    assert set(np.round(drawn, 9)) <= set(np.round(area, 9))  # a median of 87 (odd): one subject's value
    # The joint distance adds the population terms: a model 10% too large in area is 2 ln(1.1)^2 off.
    own = profiles.Measured(target.profile, target.ml_profile, dict(population.values))
    off = profiles.Measured(target.profile, target.ml_profile,
                            {**population.values, "ellipse_area_mm2": 1.1 * population.values["ellipse_area_mm2"]})
    assert profiles.joint_distance(own, own) == 0.0
    assert profiles.joint_distance(off, own) == pytest.approx(2.0 * np.log(1.1) ** 2, rel=1e-12)


def test_a_profile_finds_the_value_a_known_model_was_simulated_with():
    """The stand-in person is the model with a slow disturbance of 0.8 N m: the profile over
    0.2-3.2 N m (with the motor noise refitted) is lowest at 0.8."""
    base = pc.experiments.configs.load_config(pc.paths.study_config("delayed", "delayed.json"))
    base["env"]["slow_disturbance"], base["env"]["noise_amplitude"] = 0.8, 1.0
    params = pc.params_from_dict(base["env"])
    from pendulum_core.experiments.runs import reference_controller
    person = fit.simulated_target(params, reference_controller(base, params), seeds=(101, 102, 103, 104),
                                  seconds=30.0)
    free = (fit.FreeParameter("slow_disturbance", 0.2, 3.2, True), fit.FreeParameter("noise_amplitude", 0.1, 10.0, True))
    problem = fit.Problem("classical", base, free, person.profile, seeds=(1, 2, 3, 4), seconds=30.0)
    p = profiles.profile(problem, fit.base_values(problem), "slow_disturbance", [0.2, 0.8, 3.2], max_evals=12)
    assert np.argmin(p.distance) == 1 and np.argmin(p.fit_distance) == 1
    assert p.distance[0] > 4 * p.distance[1] and p.distance[2] > 4 * p.distance[1]
    with pytest.raises(ValueError, match="'stiffness' is not a free parameter"):
        profiles.profile(problem, {}, "stiffness", [1.0])


def _preset_copy(tmp_path, monkeypatch, name):
    """A copy of a shipped preset in a folder searched first: the study may update it."""
    from pendulum_core.paths import CONFIGS

    presets = tmp_path / "presets"
    presets.mkdir()
    shipped = json.loads((CONFIGS / "presets" / f"{name}.json").read_text())
    (presets / f"{name}.json").write_text(json.dumps(shipped))
    monkeypatch.setenv("PENDULUM_PRESETS", str(presets))
    return presets, shipped


@needs_data
def test_the_study_writes_its_table_and_intervals(tmp_path, monkeypatch):
    from pendulum_core.studies import profiles as study

    presets, shipped = _preset_copy(tmp_path, monkeypatch, "young_adult")
    out = tmp_path / "young"
    assert study.main(["--parameters", "slow_disturbance", "--points", "3", "--max-evals", "10", "--runs", "2",
                       "--seconds", "20", "--resamples", "20", "--no-ray", "--out", str(out), "--update-preset"]) == 0
    written = json.loads((presets / "young_adult.json").read_text())
    assert written["env"] == shipped["env"] and set(written["intervals"]["slow_disturbance"]) == {"low", "high",
                                                                                               "identified"}
    assert pc.make_params(preset="young_adult").slow_disturbance == shipped["env"]["slow_disturbance"]  # still valid
    record = json.loads((out / "intervals.json").read_text())
    assert set(record["intervals"]) == {"slow_disturbance"} and record["best_held_out_distance"] > 0
    assert "| `slow_disturbance` |" in (out / "profiles.md").read_text()
    assert (out / "profiles.png").stat().st_size > 0
    best = json.loads((out / "best_config.json").read_text())
    assert pc.params_from_dict(best["env"]).muscle_order == shipped["env"].get("muscle_order", 1)
    rows = list(csv.DictReader(io.StringIO((out / "profiles.csv").read_text())))
    assert len(rows) == 3 + 1 and [r["point"] for r in rows].count("preset") == 1  # the grid and the preset
    at_preset = next(r for r in rows if r["point"] == "preset")
    assert float(at_preset["value"]) == shipped["env"]["slow_disturbance"]
    assert float(at_preset["held_out_distance"]) == pytest.approx(record["preset_held_out_distance"], rel=1e-5)
    assert study.main(["--parameters", "stifness", "--no-ray", "--out", str(out)]) == 2
    assert study.main(["--hold", "muscle_time_constant", "--no-ray", "--out", str(out)]) == 2
    assert study.main(["--hold", "kp=high", "--no-ray", "--out", str(out)]) == 2
    # Held values go where the config keeps them, and leave the free list.
    problem, best = study.preset_problem("young_adult", [dist.group_target(DATA)], hold={"kp": 1.0, "stiffness": 200.0})
    assert problem.base_config["train"]["reference_kp"] == 1.0 and problem.base_config["env"]["stiffness"] == 200.0
    assert {"kp", "stiffness"}.isdisjoint(p.name for p in problem.free) and set(best) == {p.name for p in problem.free}
    assert study.main(["--grid", "sensory_delay=0.05:x", "--no-ray", "--out", str(out)]) == 2


@needs_data
def test_the_study_profiles_a_two_axis_preset_against_the_population_table_too(tmp_path, monkeypatch):
    from pendulum_core.analysis.population import parse_population_target
    from pendulum_core.studies import profiles as study

    presets, shipped = _preset_copy(tmp_path, monkeypatch, "older_adult_2d")
    out = tmp_path / "old"
    free = ["--free", "slow_disturbance=0.05:10:log", "--free", "ml_slow_disturbance=0.05:10:log",
            "--free", "kp=0.1:4:log"]
    assert study.main(["--preset", "older_adult_2d", "--target", "group:Old", "--target", "population:Old", *free,
                       "--parameters", "kp", "--points", "2", "--max-evals", "8", "--runs", "1", "--seconds", "20",
                       "--resamples", "10", "--no-ray", "--out", str(out), "--update-preset"]) == 0
    record = json.loads((out / "intervals.json").read_text())
    assert "population table" in record["target"] and set(record["intervals"]) == {"kp"}
    assert set(json.loads((presets / "older_adult_2d.json").read_text())["intervals"]) >= {"kp"}
    # Its objective is the fit's: AP, ML and the table's terms, on the preset's own body.
    problem, _ = study.preset_problem("older_adult_2d", [dist.group_target(DATA, age_group="Old")], hold={},
                                      populations=[parse_population_target("population:Old", DATA)],
                                      free=tuple(fit.parse_free(f) for f in free[1::2]))
    assert problem.ml_target is not None and len(problem.population.subjects) == 76
    assert problem.base_config["env"]["mass"] == shipped["env"]["mass"]
    assert study.main(["--preset", "young_adult", "--target", "population:Young", "--no-ray", "--out", str(out)]) == 2


@needs_data
def test_a_joint_fit_of_eyes_open_and_closed_is_resampled_by_subject_in_both_and_scored_like_the_fit():
    """The eyes presets' four conditions (the nine and the table, eyes open and closed, through
    the two-axis model): one draw of the nine for both visions and for their quotients (each a
    median of the drawn subjects' own quotients); the profile's distance of a model is the fit's
    own objective, quotient and population terms included."""
    from pendulum_core.analysis.population import parse_population_target
    from pendulum_core.analysis.romberg import subject_romberg
    from pendulum_core.studies import profiles as study

    open_, closed = dist.parse_target("group:Young:Open", DATA), dist.parse_target("group:Young:Closed", DATA)
    populations = [parse_population_target(f"population:Young:{v}", DATA) for v in ("Open", "Closed")]
    free = tuple(fit.parse_free(f) for f in ("visual_noise_theta=1e-6:0.01:log", "slow_disturbance=0.05:10:log"))
    problem, _ = study.preset_problem("young_adult_eyes_open", [open_, closed], hold={}, runs=2, seconds=20.0,
                                      free=free, populations=populations, ml_axis_from="young_adult_2d")
    two_axis = pc.make_params(preset="young_adult_2d")
    assert problem.base_config["env"]["ml_stiffness"] == two_axis.ml_stiffness and problem.ml_target is not None
    assert [c.name for c in problem.also] == ["closed"] and problem.also[0].env == {"eyes_closed": True, "on_foam": False}
    assert problem.population.vision == "Open" and problem.also[0].population.vision == "Closed"
    assert set(problem.quotients) == {"ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz"}
    with pytest.raises(ValueError, match="not a two-axis preset"):
        study.preset_problem("young_adult_eyes_open", [open_], hold={}, free=free, ml_axis_from="young_adult")
    draws = profiles.bootstrap_targets(study.bootstrap_conditions(problem, [open_, closed]), DATA,
                                       resamples=30, ml=True, quotients=tuple(problem.quotients))
    romberg = subject_romberg(DATA, subjects=open_.subjects)

    def per_subject(vision):
        return {s: dist.median_profile([dist.trial_profile(t) for t in dist.all_trials(DATA)
                                        if t.subject == s and t.vision == vision and t.surface == "Firm"])
                .values["ap_rms_mm"] for s in open_.subjects}

    rms_open, rms_closed = per_subject("Open"), per_subject("Closed")
    for d in draws:  # a median of nine drawn subjects: one subject's value in each, the same subject set
        o, c = d.conditions[""].ap.values["ap_rms_mm"], d.conditions["closed"].ap.values["ap_rms_mm"]
        who_open = {s for s, v in rms_open.items() if v == o}
        who_closed = {s for s, v in rms_closed.items() if v == c}
        assert who_open and who_closed
        assert d.quotients["ap_rms_mm"] in set(romberg.ratios["ap_rms_mm"])
    assert np.std([d.quotients["ap_rms_mm"] for d in draws]) > 0
    # Paired: the same subjects in both visions, so the two conditions' draws move together
    # (0.86 over 200 draws; drawn apart, 0.07).
    paired = profiles.bootstrap_targets(study.bootstrap_conditions(problem, [open_, closed]), DATA, resamples=200)
    rms = np.array([[d.conditions[c].ap.values["ap_rms_mm"] for c in ("", "closed")] for d in paired])
    assert np.corrcoef(rms.T)[0, 1] > 0.6
    # The model's distance by the profile is the fit's own objective on the same seeds.
    own = profiles.held_out_model(problem, problem.base_config)
    assert own is not None and set(own.quotients) == set(problem.quotients)
    held_out = dataclasses.replace(problem, seeds=fit.protocol.HELD_OUT.seeds)
    unit = np.array([p.to_unit(problem.base_config["env"][p.name]) for p in free])
    assert profiles.distance_of(problem, own) == pytest.approx(held_out.evaluate(unit).distance, rel=1e-9)


def test_every_shipped_preset_lies_inside_its_identified_intervals():
    """A preset states each fitted value with the interval the data allow: its own value must lie
    inside (an unidentified interval, the whole search range, says only that a held value was
    chosen by other means)."""
    from pendulum_core.model.params import preset_path

    checked = 0
    for name in pc.preset_names():
        preset = json.loads(preset_path(name).read_text())
        for parameter, iv in preset.get("intervals", {}).items():
            value = preset["env"].get(parameter, preset.get("controller", {}).get(parameter))
            if iv["identified"]:
                assert iv["low"] <= value <= iv["high"], (name, parameter, value, iv)
                checked += 1
    assert checked >= 20
