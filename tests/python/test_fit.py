"""Fits: a known answer recovered, the parameter mapping, and the command line's outputs and errors."""

import dataclasses
import json

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.analysis import distance as dist
from pendulum_core.experiments import fit
from pendulum_core.model.params import preset_controller

pytest.importorskip("cma", reason="cma is the optional extra 'sweep' (pip install -e '.[sweep]')")

TRUTH = dict(noise_amplitude=2.0, sensory_delay=0.12, kp=1.25, kd=0.5)


def test_known_answer_is_recovered():
    """A stand-in person simulated with known parameters (other seeds than the model's): the fit
    recovers the delay to within one step and the gains to within 10%. (In process: that Ray's
    search is the same is the next test's.)"""
    p = pc.make_params(preset="delayed", noise_amplitude=TRUTH["noise_amplitude"],
                       sensory_delay=TRUTH["sensory_delay"])
    person = fit.simulated_target(p, pc.ClassicalController.relative(p, TRUTH["kp"], TRUTH["kd"]),
                                  seeds=range(101, 107))
    free = (fit.FreeParameter("noise_amplitude", 0.3, 10.0, True), fit.FreeParameter("sensory_delay", 0.05, 0.25),
            fit.FreeParameter("kp", 0.5, 4.0, True), fit.FreeParameter("kd", 0.05, 2.0, True))
    # The start is far from the answer: kp 1.6, kd 0.3, delay 0.15 s (the preset), c 2.
    base = {"env": {"preset": "delayed"}, "train": {"reference_kp": 1.6, "reference_kd": 0.3}}
    problem = fit.Problem("classical", base, free, person.profile, seeds=(1, 2, 3, 4, 5, 6))
    result = fit.minimise(problem, max_evals=250)
    best = result.best
    assert round(best["sensory_delay"] / 0.01) == pytest.approx(12, abs=1)
    assert best["kp"] == pytest.approx(TRUTH["kp"], rel=0.10)
    assert best["kd"] == pytest.approx(TRUTH["kd"], rel=0.10)
    assert best["noise_amplitude"] == pytest.approx(TRUTH["noise_amplitude"], rel=0.25)
    # The reported distance is the best candidate's, and re-scoring the best config reproduces it.
    assert result.evaluation.distance == min(row["distance"] for row in result.history)
    params = pc.params_from_dict(result.config["env"])
    gains = [result.config["train"][f"reference_{g}"] for g in ("kp", "kd")]
    again = fit.score(params, pc.ClassicalController.relative(params, *gains), person.profile, seeds=problem.seeds)
    assert again.distance == pytest.approx(result.evaluation.distance, rel=1e-12)


def test_ray_and_in_process_evaluations_agree(ray_local):
    p = pc.make_params(preset="delayed")
    person = fit.simulated_target(p, pc.ClassicalController.relative(p, 1.3, 0.6), seeds=(7, 8))
    problem = fit.Problem("classical", {"env": {"preset": "delayed"}}, fit.CLASSICAL_FREE, person.profile, seeds=(1, 2))
    a = fit.minimise(problem, max_evals=40, popsize=8, ray=ray_local)
    b = fit.minimise(problem, max_evals=40, popsize=8)
    assert [r["distance"] for r in a.history] == [r["distance"] for r in b.history]  # seeded: same search


def test_the_subjects_study_fits_each_subject_on_their_own_body(shared_data, tmp_path):
    from pendulum_core.studies import subjects

    assert subjects.main(["--no-ray", "--subjects", "7", "--max-evals", "8", "--runs", "1", "--data", str(shared_data),
                          "--out", str(tmp_path), "--free", "kp=0.8:3:log", "--free", "kd=0.1:1.5:log"]) == 0
    rows = (tmp_path / "table-classical.csv").read_text().splitlines()
    assert rows[0].startswith("subject,height_m,mass_kg,mgh,distance,held_out_distance,converged") and len(rows) == 2
    config = json.loads((tmp_path / "subject-7-classical" / "best_config.json").read_text())
    own = pc.body(1.827, 68.7)  # trials.csv: the tallest subject
    assert config["env"]["length"] == pytest.approx(own.com_height, rel=1e-12)
    assert rows[1].split(",")[3] == f"{own.mgh():.1f}"
    summary = json.loads((tmp_path / "subject-7-classical" / "fit.json").read_text())
    assert float(rows[1].split(",")[5]) == round(summary["held_out"]["distance"], 4)
    assert "| m g h (N m/rad) | distance | held out | converged |" in (tmp_path / "table-classical.md").read_text()


class _Landscape(fit.Problem):
    """A stand-in objective over (kp, kd) in the unit cube, no simulation: `shape` of the point."""

    def __init__(self, shape):
        super().__init__("classical", {"train": {"reference_kp": 1.0, "reference_kd": 0.2}},
                         (fit.FreeParameter("kp", 0.5, 4.0), fit.FreeParameter("kd", 0.05, 2.0)), None)
        self.shape = shape

    def evaluate(self, unit_x, tag=""):
        return fit.Evaluation(float(self.shape(np.asarray(unit_x))), {}, 0, {})


def test_a_search_that_stops_on_a_plateau_restarts_until_the_budget_is_spent():
    """Flat (every candidate falls, say) except a basin that the base's start does not see: the
    first run stops on the flat fitness, and the restarts, from random points with twice the
    population each, find the basin, twice."""
    def shape(u):
        r = np.linalg.norm(u - np.array([0.8, 0.7]))
        return 101.0 if r > 0.3 else 0.3 + r ** 2  # a distance's optimum is never 0

    result = fit.minimise(_Landscape(shape), max_evals=1200, seed=3)
    first = result.runs[0]
    assert first.best == 101.0 and {"tolfun", "tolflatfitness"} & set(first.stop) and first.evaluations < 100
    assert [r.popsize for r in result.runs[:3]] == [6, 12, 24] and len(result.runs) >= 3
    assert sum(r.evaluations for r in result.runs) == result.evaluations <= 1200 + result.runs[-1].popsize
    assert result.evaluation.distance < 0.3 + 1e-6 and result.best["kp"] == pytest.approx(0.5 + 0.8 * 3.5, abs=1e-3)
    assert result.converged and result.verdict().startswith("converged")
    assert {row["restart"] for row in result.history} == set(range(len(result.runs)))
    # Reproducible: the restarts' starts are seeded.
    again = fit.minimise(_Landscape(shape), max_evals=1200, seed=3)
    assert [r["distance"] for r in again.history] == [r["distance"] for r in result.history]


@dataclasses.dataclass
class _OtherSeedsDisagree(fit.Problem):
    """A bowl on the search's seeds; on the selection seeds the order of its values is reversed,
    so that the selection must pick the leader the search ranked last."""

    def evaluate(self, unit_x, tag=""):
        d = float(np.sum((np.asarray(unit_x) - 0.3) ** 2)) + 1.0
        return fit.Evaluation(1.0 / d if self.seeds[0] == fit.protocol.SELECTION.seed0 else d, {}, 0, {})


def test_selection_on_other_seeds_chooses_among_the_searchs_distinct_leaders():
    problem = _OtherSeedsDisagree("classical", {"train": {"reference_kp": 1.0, "reference_kd": 0.2}},
                                  (fit.FreeParameter("kp", 0.5, 4.0), fit.FreeParameter("kd", 0.05, 2.0)), None)
    plain = fit.minimise(problem, max_evals=300, seed=1)
    assert plain.selection == () and plain.evaluation.distance == min(r["distance"] for r in plain.history)
    chosen = fit.minimise(problem, max_evals=300, seed=1, select=7)
    assert len(chosen.selection) == 7
    search = [row[1] for row in chosen.selection]
    assert search == sorted(search) and search[0] == plain.evaluation.distance  # best first, the best among them
    # Distinct: kept points are at least the spread apart in the unit cube.
    unit = {r["candidate"]: [fit.FreeParameter("kp", 0.5, 4.0).to_unit(r["kp"]),
                             fit.FreeParameter("kd", 0.05, 2.0).to_unit(r["kd"])] for r in chosen.history}
    kept = [np.array(unit[row[0]]) for row in chosen.selection]
    assert min(np.linalg.norm(a - b) for i, a in enumerate(kept) for b in kept[i + 1:]) >= fit.SELECTION_SPREAD * 2 ** 0.5
    # On the selection seeds the order is reversed, so the last leader wins.
    assert chosen.best_tag == chosen.selection[-1][0] and chosen.evaluation.distance == search[-1]
    assert all(row[2] == pytest.approx(1.0 / row[1]) for row in chosen.selection)


def test_distinct_leaders_skip_near_copies_of_a_better_candidate():
    c = [(1.0, [0.5, 0.5]), (1.01, [0.51, 0.5]), (1.2, [0.9, 0.1]), (1.1, [0.2, 0.2]), (1.3, [0.21, 0.2])]
    assert [d for d, _ in fit.distinct_leaders(c, 3)] == [1.0, 1.1, 1.2]
    assert [d for d, _ in fit.distinct_leaders(c, 10, spread=0.0)] == [1.0, 1.01, 1.1, 1.2, 1.3]


def test_a_search_says_when_it_has_not_converged():
    bowl = _Landscape(lambda u: float(np.sum((u - 0.3) ** 2)) + 1.0)
    short = fit.minimise(bowl, max_evals=30, tolfun=1e-12)
    assert len(short.runs) == 1 and not short.converged
    assert "did not converge: the budget ran out in the first CMA-ES run" in short.verdict()
    # Runs from different starts that end apart: the verdict says how far.
    run = lambda best: fit.CmaRun({}, 6, 60, {"tolfun": 1e-3}, best)  # noqa: E731
    apart = dataclasses.replace(short, runs=(run(1.0), run(1.5), run(2.0)))
    assert not apart.converged and "the second best (1.5) is 50% above the best (1)" in apart.verdict()
    assert dataclasses.replace(short, runs=(run(1.0), run(2.0), run(1.04))).converged
    # Near a distance of 0 (as many free parameters as measures) the runs agree in absolute terms.
    assert dataclasses.replace(short, runs=(run(1e-9), run(0.004))).converged
    near = dataclasses.replace(short, runs=(run(1e-9), run(0.08)))
    assert not near.converged and "the second best (0.08) is 0.08 above the best (1e-09)" in near.verdict()
    with pytest.raises(ValueError, match="less than one generation"):
        fit.minimise(bowl, max_evals=3)


def test_free_parameters_map_their_range_onto_the_unit_interval():
    lin, log = fit.FreeParameter("kp", 0.5, 4.0), fit.FreeParameter("noise_amplitude", 0.1, 10.0, True)
    assert lin.from_unit(0.5) == pytest.approx(2.25) and log.from_unit(0.5) == pytest.approx(1.0)
    for p in (lin, log):
        for v in (p.low, p.high, 0.9 * p.low + 0.1 * p.high):
            assert p.from_unit(p.to_unit(v)) == pytest.approx(v, rel=1e-12)
        assert p.to_unit(p.high * 2) == 1.0 and p.from_unit(-0.3) == p.low  # clipped to the bounds
    assert fit.parse_free("slow_time_constant=0.5:60:log") == fit.FreeParameter("slow_time_constant", 0.5, 60.0, True)
    for bad in ("kp", "kp=1", "kp=2:1", "kp=a:b", "kp=0:1:log", "kp=1:2:lin"):
        with pytest.raises(ValueError, match="--free"):
            fit.parse_free(bad)


def test_fall_is_penalised_above_every_standing_candidate():
    p = pc.make_params(preset="delayed")
    person = fit.simulated_target(p, pc.ClassicalController.relative(p, 1.3, 0.6), seeds=(7,))
    weak = fit.score(p, pc.ClassicalController.relative(p, 0.5, 0.1), person.profile, seeds=(1, 2))
    assert weak.fell == 2 and weak.distance == fit.FALL_PENALTY + 1.0


def _main(tmp_path, *args):
    return fit.main(["--target", "subject:2", "--no-ray", "--out", str(tmp_path / "out"), *args])


def test_command_line_writes_config_history_plot_and_report(shared_data, tmp_path):
    assert _main(tmp_path, "--data", str(shared_data), "--max-evals", "24", "--runs", "2",
                 "--free", "kp=0.8:3:log", "--free", "kd=0.1:1.5:log", "--free", "noise_amplitude=0.3:8:log") == 0
    out = tmp_path / "out"
    for name in ("best_config.json", "history.csv", "convergence.png", "psd.png", "traces.png", "fit.json",
                 "report.md", "report.html"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "fit.json").read_text())
    config = json.loads((out / "best_config.json").read_text())
    assert config["train"]["reference_kp"] == summary["best"]["kp"]
    # The base config (the delayed preset's model) whole, as the trainer writes one, with the fit's
    # values in place.
    preset = pc.load_preset("delayed")
    assert all(config["env"][k] == v for k, v in preset.items() if k != "noise_amplitude")
    assert config["env"]["noise_amplitude"] == summary["best"]["noise_amplitude"] != preset["noise_amplitude"]
    assert set(config) >= {"env", "agent", "train", "output"} and "preset" not in config["env"]
    # The model's body is the subject's own (trials.csv: 154 cm, 44 kg), and the report says so.
    own = pc.body(1.54, 44.0)
    assert {k: config["env"][k] for k in ("mass", "length", "inertia")} == pytest.approx(own.params(), rel=1e-12)
    assert summary["body"]["source"] == "subject 2's own" and summary["body"]["mgh"] == pytest.approx(own.mgh())
    report = (out / "report.md").read_text()
    assert "Body: subject 2's own (1.54 m, 44 kg)" in report
    kp = summary["best"]["kp"]
    assert f"| kp | {kp:.3g} | 0.8-3 | log | {kp * own.mgh():.3g} N m/rad |" in report
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + summary["evaluations"] and rows[0].startswith("generation,restart,candidate,kp,kd")
    assert summary["target"]["trials"] == list(dist.subject_target(shared_data, 2).trials)
    assert "| AP F50 (Hz) |" in (out / "report.md").read_text()
    # Scored again on seeds the fit never used (the fit ran seeds 1 and 2), as fit.score does it.
    held = summary["held_out"]
    assert held["seeds"] == list(range(2000, 2010))
    params = pc.params_from_dict(config["env"])
    again = fit.score(params, pc.ClassicalController.relative(params, config["train"]["reference_kp"],
                                                             config["train"]["reference_kd"]),
                      fit.dist.subject_target(shared_data, 2).profile, seeds=held["seeds"])
    assert held["distance"] == pytest.approx(again.distance, rel=1e-9)
    assert f"on 10 seeds the fit never used" in (out / "report.md").read_text()
    assert summary["verdict"].startswith(("converged", "did not converge")) and summary["runs"]


def test_a_fit_can_keep_the_base_configs_body(shared_data, tmp_path):
    assert _main(tmp_path, "--data", str(shared_data), "--max-evals", "8", "--runs", "1", "--body", "base",
                 "--free", "kp=0.8:3:log", "--free", "kd=0.1:1.5:log") == 0
    config = json.loads((tmp_path / "out" / "best_config.json").read_text())
    thesis = pc.Params()  # the delayed preset keeps the thesis's body
    assert (config["env"]["mass"], config["env"]["length"], config["env"]["inertia"]) == (thesis.mass, thesis.length, 0.0)
    assert json.loads((tmp_path / "out" / "fit.json").read_text())["body"] == {"source": "base config"}


@pytest.mark.parametrize("args, needle", [
    (["--free", "sensory_dealy=0.1:0.2"], "did you mean 'sensory_delay'"),
    (["--free", "agent.actor_lr=1e-5:1e-3:log"], "learned controller only"),
    (["--free", "kp=1:2", "--free", "kp=1:3"], "given twice"),
    (["--fix", "kq"], "--fix ['kq']"),
    (["--target", "subject:99"], "subject 99"),
    (["--base", "nowhere.json"], "nowhere.json"),
    (["--runs", "0"], "--runs"),
    (["--free", "kp=0.8:3:log"], "at least 2 free parameters"),
])
def test_bad_input_fails_with_one_line_and_writes_nothing(shared_data, tmp_path, capsys, args, needle):
    assert _main(tmp_path, "--data", str(shared_data), *args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "out").exists()


def test_several_trainings_of_a_candidate_average_their_scores():
    a = fit.Evaluation(1.0, {"psd": 0.4, "ap_rms_mm": 0.6}, 0, {"ap_rms_mm": 3.0})
    b = fit.Evaluation(3.0, {"psd": 2.0, "ap_rms_mm": 1.0}, 0, {"ap_rms_mm": 5.0})
    m = fit._mean_evaluation([a, b])
    assert (m.distance, m.terms, m.fell, m.values) == (2.0, {"psd": 1.2, "ap_rms_mm": 0.8}, 0, {"ap_rms_mm": 4.0})
    fallen = fit.Evaluation(fit.FALL_PENALTY + 0.5, {}, 2, {})
    m = fit._mean_evaluation([a, fallen])
    assert m.distance == pytest.approx((1.0 + fit.FALL_PENALTY + 0.5) / 2) and m.fell == 2
    assert m.terms == {} and m.values == {"ap_rms_mm": 3.0}  # the values of the training that stood


# --- the population table as a target -------------------------------------------------------

def _table_by_hand(path, age_group, vision):
    """BDSinfoCOP.txt read with the csv module: per subject the median of each trial value (and
    of height and mass) over the group's firm-surface trials in the condition."""
    import csv
    import gzip

    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "rt", newline="") as f:
        rows = [r for r in csv.DictReader(f, delimiter="\t")
                if (r["AgeGroup"], r["Vision"], r["Surface"]) == (age_group, vision, "Firm")]
    per_subject = {}
    for r in rows:
        per_subject.setdefault(r["Subject"], []).append(r)
    med = lambda col, scale, rs: float(np.median([float(r[col]) for r in rs])) * scale  # noqa: E731
    columns = {"ellipse_area_mm2": ("COParea", 100.0), "resultant_velocity_mm_s": ("COPvelo", 10.0),
               "mean_frequency_hz": ("COPmfreq", 1.0), "height_m": ("Height", 0.01), "mass_kg": ("Weight", 1.0)}
    return {name: float(np.median([med(col, scale, rs) for rs in per_subject.values()]))
            for name, (col, scale) in columns.items()}, len(per_subject)


@pytest.mark.parametrize("group, vision", [("Young", "Open"), ("Old", "Closed")])
def test_a_population_target_is_the_median_over_subjects_of_each_subjects_median(shared_data, group, vision):
    from pendulum_core.analysis.population import parse_population_target

    target = parse_population_target(f"population:{group}:{vision}", shared_data)
    expected, n = _table_by_hand(shared_data / "hbedb" / "BDSinfoCOP.txt", group, vision)
    assert len(target.subjects) == n == {"Young": 87, "Old": 76}[group]
    for name, value in target.values.items():
        assert value == pytest.approx(expected[name], rel=1e-12), name
    assert (target.height_m, target.mass_kg) == pytest.approx((expected["height_m"], expected["mass_kg"]), rel=1e-12)
    assert target.vision == vision


def test_population_terms_are_the_log_ratios_of_the_runs_median_dataset_measures():
    from pendulum_core.analysis.population import PopulationTarget
    from pendulum_core.analysis.reference import dataset_measures
    from pendulum_core.experiments import protocol

    p = pc.make_params(preset="young_adult_2d")
    ctl = pc.ClassicalController.relative(p, **preset_controller("young_adult_2d"))
    target = PopulationTarget("t", {"resultant_velocity_mm_s": 8.0, "ellipse_area_mm2": 200.0,
                                    "mean_frequency_hz": 0.2}, (1,), "Open", "Firm", 1.7, 65.0)
    e = fit.score(p, ctl, None, seeds=(1, 2, 3), population=target, population_weight=2.0)
    runs = protocol.simulate_analysed(p, ctl, (1, 2, 3), 60.0)
    # The dataset's way, by hand: the low-passed COP of each axis after the transient.
    per_run = [dataset_measures(protocol.cop_mm(r, "ap"), protocol.cop_mm(r, "ml"), r.fs) for r in runs]
    for m, tv in target.values.items():
        med = np.median([r[m] for r in per_run])
        assert e.values[f"population:{m}"] == pytest.approx(med, rel=1e-12)
        assert e.terms[f"population:{m}"] == pytest.approx(2.0 * np.log(med / tv) ** 2, rel=1e-12)
    assert e.distance == pytest.approx(sum(e.terms.values()), rel=1e-15) and len(e.terms) == 3


def test_a_population_target_finds_the_ml_disturbance_it_was_measured_from():
    """A stand-in population measured from a two-axis model with a known ML slow disturbance
    (other seeds than the candidates'): over a grid of it, the fit's distance is least within 20%
    of it, through the population terms (the AP profile does not see the ML axis)."""
    from pendulum_core.analysis.population import PopulationTarget
    from pendulum_core.experiments import protocol

    truth = 2.0
    # Both disturbances' correlation times well inside a run, so that six runs of 60 s measure
    # the level (the preset's drifts, 25 s AP and 53 s ML, leave six runs' area to chance).
    quick = {"ml_slow_time_constant": 5.0, "slow_time_constant": 5.0}
    p = pc.make_params(preset="young_adult_2d", ml_slow_disturbance=truth, **quick)
    ctl = pc.ClassicalController.relative(p, **preset_controller("young_adult_2d"))
    runs = protocol.simulate_analysed(p, ctl, range(101, 107), 60.0)
    measured = [protocol.two_axis_measures(r) for r in runs]
    person = PopulationTarget("stand-in", {m: float(np.median([r[m] for r in measured]))
                                           for m in ("resultant_velocity_mm_s", "ellipse_area_mm2",
                                                     "mean_frequency_hz")}, (1,), "Open", "Firm", 1.7, 65.0)
    base = {"env": {"preset": "young_adult_2d", **quick},
            "train": {f"reference_{k}": v for k, v in preset_controller("young_adult_2d").items()}}
    profile = protocol.median_profile(runs)
    problem = fit.Problem("classical", base, (fit.FreeParameter("ml_slow_disturbance", 0.05, 10.0, True),),
                          profile, seeds=(1, 2, 3, 4, 5, 6), population=person)
    grid = np.geomspace(0.5, 8.0, 13)  # a factor 4 either side, steps of 26%
    evaluations = [problem.evaluate([problem.free[0].to_unit(v)]) for v in grid]
    best = grid[int(np.argmin([e.distance for e in evaluations]))]
    assert best == pytest.approx(truth, rel=0.2)
    ap_terms = [sum(v for k, v in e.terms.items() if not k.startswith("population:")) for e in evaluations]
    assert np.ptp(ap_terms) < 0.05 * np.ptp([e.distance for e in evaluations])  # the ML axis moves the table's terms


def test_command_line_fits_recorded_trials_and_the_population_table_together(shared_data, tmp_path):
    from pendulum_core.paths import CONFIGS

    out = tmp_path / "out"
    assert fit.main(["--target", "group:Young", "--target", "population:Young", "--target", "population:Young:Closed",
                     "--base", str(CONFIGS / "studies" / "two_axes" / "default_2d.json"), "--no-ray",
                     "--data", str(shared_data), "--out", str(out), "--max-evals", "8", "--popsize", "4",
                     "--runs", "1", "--select", "0", "--free", "ml_noise_amplitude=0.05:5:log",
                     "--free", "ml_slow_disturbance=0.05:10:log"]) == 0
    summary = json.loads((out / "fit.json").read_text())
    assert [(p["condition"], p["subjects"]) for p in summary["population"]] == [("target", 87),
                                                                              ("population-closed", 87)]
    assert summary["also"] == []  # the eyes-closed condition has no recorded trials, only the table's
    assert {"population:ellipse_area_mm2", "population-closed:population:ellipse_area_mm2"} <= set(summary["terms"])
    # The body is the population group's median (1.66 m, 63.05 kg), not the nine subjects'.
    assert summary["body"]["source"] == "the median height and mass of 87 subjects"
    assert (summary["body"]["height_m"], summary["body"]["mass_kg"]) == pytest.approx((1.66, 63.05))
    report = (out / "report.md").read_text()
    assert "Population table: young adults, eyes closed, firm surface (population table)" in report
    assert "| 95% ellipse area (mm^2) |" in report
    # A two-axis model fits the recordings' ML COP too (the nine subjects' COPy).
    ml = dist.group_target(shared_data, axis="ml").profile
    assert {f"ml:{m}" for m in dist.MEASURES} | {"ml:psd"} <= set(summary["terms"])
    assert summary["model_values"]["ml:ap_rms_mm"] > 0 and "| ML RMS (mm) |" in report
    assert f"| ML RMS (mm) | {summary['model_values']['ml:ap_rms_mm']:.3g} | {ml.values['ap_rms_mm']:.3g} |" in report


@pytest.mark.parametrize("args, needle", [
    (["--target", "population:Young"], "no ML axis"),  # the default base is one-axis
    (["--target", "population:Young:Open:Sand", "--base", "configs/studies/two_axes/default_2d.json"],
     "Firm or Foam only"),
    (["--target", "population:Young:Open:Foam", "--target", "population:Young:Open:Foam",
      "--base", "configs/studies/two_axes/default_2d.json"], "same population condition twice"),
    (["--target", "population:Young", "--target", "population:Young:Open",
      "--base", "configs/studies/two_axes/default_2d.json"], "same population condition twice"),
    (["--target", "population:Young", "--population-weight", "0",
      "--base", "configs/studies/two_axes/default_2d.json"], "--population-weight"),
])
def test_bad_population_targets_fail_with_one_line(shared_data, tmp_path, capsys, monkeypatch, args, needle):
    from pendulum_core.paths import ROOT

    monkeypatch.chdir(ROOT)
    assert _main(tmp_path, "--data", str(shared_data), *args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "out").exists()


def test_a_fit_to_the_population_table_alone_has_only_its_terms(shared_data, tmp_path):
    from pendulum_core.paths import CONFIGS

    out = tmp_path / "out"
    assert fit.main(["--target", "population:Old", "--base", str(CONFIGS / "studies" / "two_axes" / "default_2d.json"),
                     "--no-ray", "--data", str(shared_data), "--out", str(out), "--max-evals", "8", "--popsize", "4",
                     "--runs", "1", "--select", "0", "--free", "slow_disturbance=0.05:10:log",
                     "--free", "ml_slow_disturbance=0.05:10:log"]) == 0
    summary = json.loads((out / "fit.json").read_text())
    assert set(summary["terms"]) == {"population:resultant_velocity_mm_s", "population:ellipse_area_mm2",
                                     "population:mean_frequency_hz"}
    assert summary["target"]["values"] is None and len(summary["target"]["subjects"]) == 76
    assert summary["distance"] == pytest.approx(sum(summary["terms"].values()))
    report = (out / "report.md").read_text()
    assert "no recorded trials" in report and "| AP RMS (mm) |" not in report


def test_foam_groups_put_the_model_on_foam_and_free_the_foams_noise(shared_data, tmp_path, capsys):
    """population:...:Foam is the table's foam-surface group (1176 mm^2 and 22.2 mm/s for the
    young with the eyes open, re-read here with numpy), fitted with the model on foam: the first
    target's condition in the base env, a further one as its own condition with on_foam."""
    from pendulum_core.analysis.data import load_hbedb_metadata
    from pendulum_core.analysis.population import per_subject_values
    from pendulum_core.paths import CONFIGS

    base = str(CONFIGS / "studies" / "two_axes" / "default_2d.json")
    assert fit.main(["--list-free", "--target", "population:Young:Open:Foam", "--base", base]) == 0
    listed = [ln.split("=")[0] for ln in capsys.readouterr().out.split()]
    assert {"foam_noise_theta", "foam_noise_omega", "ml_foam_noise_theta", "ml_foam_noise_omega"} <= set(listed)
    out = tmp_path / "out"
    assert fit.main(["--target", "population:Young:Open:Foam", "--target", "population:Young:Closed:Foam",
                     "--base", base, "--no-ray", "--data", str(shared_data), "--out", str(out), "--max-evals", "8",
                     "--popsize", "4", "--runs", "1", "--select", "0", "--free", "foam_noise_theta=1e-5:0.03:log",
                     "--free", "ml_foam_noise_theta=1e-5:0.03:log"]) == 0
    summary = json.loads((out / "fit.json").read_text())
    assert [p["condition"] for p in summary["population"]] == ["target", "population-closed-foam"]
    table = load_hbedb_metadata(shared_data / "hbedb" / "BDSinfoCOP.txt")
    young = np.unique(table.subject[table.select(age_group="Young", vision="Open", surface="Foam")])
    by_hand = {m: float(np.median(v[np.isfinite(v)])) for m, v in per_subject_values(table, young, "Open", "Foam").items()}
    assert summary["population"][0]["values"] == pytest.approx(by_hand, rel=1e-12)
    assert by_hand["ellipse_area_mm2"] > 5 * 195  # about six times the firm surface's
    best = json.loads((out / "best_config.json").read_text())
    assert best["env"]["on_foam"] is True and best["env"]["eyes_closed"] is False
    conditions = fit.joint_conditions(fit.population_stand_in(parse(shared_data, "Young:Open:Foam")), [],
                                      [parse(shared_data, "Young:Open:Foam"), parse(shared_data, "Young:Closed"),
                                       parse(shared_data, "Young:Closed:Foam")], two_axis=True, data_dir=shared_data)
    assert conditions.population.surface == "Foam"
    assert [(c.name, c.env) for c in conditions.also] == [
        ("population-closed", {"eyes_closed": True, "on_foam": False}),
        ("population-closed-foam", {"eyes_closed": True, "on_foam": True})]


def parse(data, group):
    from pendulum_core.analysis.population import parse_population_target

    return parse_population_target(f"population:{group}", data)


def test_a_fit_needs_a_target(shared_data, tmp_path, capsys):
    with pytest.raises(SystemExit):
        fit.main(["--no-ray", "--data", str(shared_data), "--out", str(tmp_path)])
    assert "give --target or --recording" in capsys.readouterr().err


def test_an_lqg_fit_finds_objective_weights_whose_optimum_sways_like_the_person():
    """--controller lqg: each candidate is the LQG optimum of its own reward weights. A stand-in
    person is that optimum at known weights (other seeds); from weights 10x and 20x off, the fit
    finds weights whose optimum is as close to the person as the true weights' own optimum is.
    (The weights are found along a ridge: w_rate / w_tau is what the sway tells best.)"""
    from pendulum_core.model import linear

    p = pc.make_params(preset="delayed", w_omega=0.1, w_tau=0.5, w_rate=5.0)
    person = fit.simulated_target(p, linear.lqg_controller(p).controller, seeds=range(101, 107))
    free = (fit.FreeParameter("w_tau", 1e-3, 10.0, True), fit.FreeParameter("w_rate", 1e-2, 1e3, True))
    base = {"env": {"preset": "delayed", "w_omega": 0.1, "w_tau": 0.05, "w_rate": 100.0}}
    problem = fit.Problem("lqg", base, free, person.profile, seeds=(1, 2, 3, 4, 5, 6))
    start = fit.score(pc.params_from_dict(base["env"]), linear.lqg_controller(pc.params_from_dict(base["env"])).controller,
                      person.profile, seeds=problem.seeds)
    truth = fit.score(p, linear.lqg_controller(p).controller, person.profile, seeds=problem.seeds)
    result = fit.minimise(problem, max_evals=120)
    assert result.evaluation.distance <= 1.2 * truth.distance < start.distance
    assert result.best["w_rate"] / result.best["w_tau"] == pytest.approx(10.0, rel=0.5)
