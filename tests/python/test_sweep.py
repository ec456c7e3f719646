"""experiments.sweep: expansion and validation of sweep files, evaluation of a run against an
independent computation, and sweeps on a local Ray (two CPUs) that resume and survive faults."""

import csv
import json
import math
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy import integrate
from scipy import signal as sps

import pendulum_core as pc
from pendulum_core.experiments import sweep as sw
from pendulum_core.experiments import sweep_spec as spec_
from pendulum_core.experiments import trainer
from pendulum_core.analysis.reference import BUILTIN

ROOT = pathlib.Path(__file__).resolve().parents[2]

# A training of a few seconds: enough steps for the trainer to write every file and evaluate once.
SHORT = {
    "agent": {"batch_size": 64, "buffer_size": 5000, "actor_hidden": [32, 32], "critic_hidden": [32, 32]},
    "train": {"total_steps": 1500, "learning_starts": 500, "eval_every": 1500, "eval_episodes": 1,
              "eval_seconds": 10.0, "checkpoint_every": 1000},
}
EVAL = {"seeds": 2, "seconds": 15}


@pytest.fixture
def base(tmp_path):
    path = tmp_path / "base.json"
    path.write_text(json.dumps(SHORT))
    return path


def write_sweep(folder, name="sweep.json", **spec):
    spec.setdefault("base", "base.json")
    spec.setdefault("out", "out")
    spec.setdefault("eval", EVAL)
    path = folder / name
    path.write_text(json.dumps(spec))
    return path


def run_sweep(folder, sweep_file, *args, timeout=240):
    return subprocess.run([sys.executable, "-m", "pendulum_core", "sweep", str(sweep_file), "--workers", "2", *args],
                          capture_output=True, text=True, cwd=folder, timeout=timeout)


def start_sweep(folder, sweep_file, *args):
    """The sweep as a background process in a session of its own (so that what Ray leaves behind
    can be cleaned up with the session), its output in FOLDER/sweep.log."""
    with open(folder / "sweep.log", "w") as log:
        return subprocess.Popen([sys.executable, "-m", "pendulum_core", "sweep", str(sweep_file), *args], cwd=folder,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def trainers(folder):
    """{pid: (parent pid, run dir)} of the build/train processes training into FOLDER."""
    found = {}
    for entry in pathlib.Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        args = [c.decode(errors="replace") for c in cmd]
        if args and args[0].endswith("/train") and "--run-dir" in args:
            run_dir = args[args.index("--run-dir") + 1]
            if run_dir.startswith(str(folder)):
                found[int(entry.name)] = (ppid, run_dir)
    return found


def wait_for(condition, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def kill_session(proc):
    """End whatever is left of a sweep started by start_sweep: its session's processes."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def results(out):
    return {d.name: json.loads((d / "result.json").read_text()) for d in sorted((out / "points").iterdir())
            if (d / "result.json").is_file()}


def mtimes(out, name):
    return {d.name: (d / name).stat().st_mtime_ns for d in (out / "points").iterdir() if (d / name).is_file()}


# ---------------------------------------------------------------------------------------------
# Expansion and validation (no trainer needed)


def test_grid_expands_to_the_product_and_ids_follow_the_overrides_not_the_order(base):
    grid = {"env.filter_factor": [0.1, 0.5], "agent.actor_lr": [1e-4, 3e-4, 1e-3]}
    s = spec_.parse_sweep({"base": str(base), "grid": grid}, base.parent / "a.json")
    assert [p.overrides for p in s.points] == [
        {"env.filter_factor": f, "agent.actor_lr": lr} for f in (0.1, 0.5) for lr in (1e-4, 3e-4, 1e-3)]
    assert s.swept == ["env.filter_factor", "agent.actor_lr"]
    assert s.out == (pathlib.Path.cwd() / "runs" / "sweeps" / "a").resolve()
    ids = {json.dumps(p.overrides, sort_keys=True): p.id for p in s.points}
    assert len(set(ids.values())) == 6
    assert s.points[0].id.startswith("actor_lr=0.0001_filter_factor=0.1-")
    # The same points written in another order map to the same directories.
    other = {"agent.actor_lr": [1e-3, 3e-4, 1e-4], "env.filter_factor": [0.5, 0.1]}
    s2 = spec_.parse_sweep({"base": str(base), "grid": other}, base.parent / "a.json")
    assert {json.dumps(p.overrides, sort_keys=True): p.id for p in s2.points} == ids
    # A value that differs in the last digit is another point.
    assert spec_.point_id({"env.filter_factor": 0.1}) != spec_.point_id({"env.filter_factor": 0.1000001})


def test_list_seeds_and_fixed_overrides(base):
    points = [{"env.filter_factor": 0.2}, {"agent.algorithm": "td3", "env.filter_factor": 0.4}]
    spec = {"base": str(base), "list": points,
            "seeds": [3, 4], "set": {"train.total_steps": 2000}, "out": "elsewhere"}
    s = spec_.parse_sweep(spec, base.parent / "b.json")
    assert [p.overrides for p in s.points] == [
        {"env.filter_factor": 0.2, "train.seed": 3}, {"env.filter_factor": 0.2, "train.seed": 4},
        {"agent.algorithm": "td3", "env.filter_factor": 0.4, "train.seed": 3},
        {"agent.algorithm": "td3", "env.filter_factor": 0.4, "train.seed": 4}]
    assert s.swept == ["env.filter_factor", "train.seed", "agent.algorithm"]
    assert trainer.config_args(s.base, s.overrides(s.points[2])) == [
        "--config", str(base.resolve()), "--set", "train.total_steps=2000", "--set", 'agent.algorithm="td3"',
        "--set", "env.filter_factor=0.4", "--set", "train.seed=3"]
    assert s.out == (pathlib.Path.cwd() / "elsewhere").resolve()
    assert s.point_dir(s.points[0]) == s.out / "points" / s.points[0].id


def test_a_list_point_may_change_a_value_of_set(base):
    """'set' is every point's start; in a list a point's own value wins (a grid may not sweep a
    key of 'set': test_bad_sweep_files...)."""
    spec = {"base": str(base), "set": {"env.filter_factor": 0.3, "train.total_steps": 2000},
            "list": [{"env.filter_factor": 0.2}, {}]}
    s = spec_.parse_sweep(spec, base.parent / "b.json")
    assert [s.overrides(p) for p in s.points] == [{"env.filter_factor": 0.2, "train.total_steps": 2000},
                                                  {"env.filter_factor": 0.3, "train.total_steps": 2000}]
    assert trainer.config_args(s.base, s.overrides(s.points[0]))[-4:] == [
        "--set", "env.filter_factor=0.2", "--set", "train.total_steps=2000"]


def test_random_sample_is_seeded_reproducible_and_follows_its_distributions(base):
    params = {"agent.actor_lr": {"low": 3e-5, "high": 3e-4, "log": True},
              "env.filter_factor": {"low": 0.1, "high": 0.9},
              "agent.n_step": {"low": 1, "high": 4, "integer": True},
              "agent.algorithm": {"choices": ["ddpg", "td3"]}}

    def sample(n, seed):
        spec = {"base": str(base), "random": {"n": n, "seed": seed, "params": params}}
        return [p.overrides for p in spec_.parse_sweep(spec, base.parent / "r.json").points]

    a = sample(2000, 7)
    assert a == sample(2000, 7)
    assert a != sample(2000, 8)
    assert sample(50, 7) == a[:50]  # a larger n extends the same sample: a grown sweep resumes
    lr = np.array([p["agent.actor_lr"] for p in a])
    ff = np.array([p["env.filter_factor"] for p in a])
    n_step = np.array([p["agent.n_step"] for p in a])
    assert lr.min() >= 3e-5 and lr.max() <= 3e-4 and ff.min() >= 0.1 and ff.max() <= 0.9
    # Log-uniform: half below the geometric mean; uniform: half below the midpoint (binomial SD 1.1%).
    assert abs(np.mean(lr < math.sqrt(3e-5 * 3e-4)) - 0.5) < 0.04
    assert abs(np.mean(ff < 0.5) - 0.5) < 0.04
    assert n_step.dtype.kind == "i" and sorted(set(n_step.tolist())) == [1, 2, 3, 4]
    assert all(abs(np.mean(n_step == k) - 0.25) < 0.04 for k in (1, 2, 3, 4))
    assert abs(np.mean([p["agent.algorithm"] == "td3" for p in a]) - 0.5) < 0.04


@pytest.mark.parametrize("spec, needle", [
    ({"gird": {"env.filter_factor": [0.1]}}, "unknown key 'gird'; did you mean 'grid'?"),
    ({}, "needs exactly one of 'grid', 'list' or 'random'"),
    ({"grid": {"env.filter_factor": [0.1]}, "list": [{}]}, "exactly one of"),
    ({"grid": {"env.filter_factor": 0.1}}, "'grid.env.filter_factor' must be a non-empty list"),
    ({"grid": {"filter_factor": [0.1]}}, "'filter_factor' is not a dotted config key"),
    ({"grid": {"output.run_dir": ["x"]}}, "'output.run_dir' is set by the sweep"),
    ({"grid": {"env.filter_factor": [0.1, None]}}, "a value of 'grid.env.filter_factor'"),
    ({"list": [{"env.filter_factor": 0.1}, {"env.filter_factor": 0.1}]}, "points 0 and 1 are the same"),
    ({"list": [3]}, "'list[0]' must be an object"),
    ({"random": {"n": 5, "seed": 0, "params": {"agent.actor_lr": {"low": 1e-3, "high": 1e-4}}}},
     "'random.params.agent.actor_lr': 'low' must be below 'high'"),
    ({"random": {"n": 5, "seed": 0, "params": {"agent.actor_lr": {"low": 0, "high": 1e-4, "log": True}}}},
     "a log-uniform range needs low > 0"),
    ({"random": {"n": 5, "seed": 0, "params": {"agent.actor_lr": {"lo": 0, "high": 1e-4}}}},
     "unknown key 'lo'; did you mean 'low'?"),
    ({"random": {"n": 0, "seed": 0, "params": {"agent.actor_lr": {"low": 1e-5, "high": 1e-4}}}}, "'random.n'"),
    ({"random": {"seed": 0, "params": {"agent.actor_lr": {"low": 1e-5, "high": 1e-4}}}}, "'random.n' is missing"),
    ({"grid": {"env.filter_factor": [0.1]}, "set": {"env.filter_factor": 0.2}},
     "'env.filter_factor' is both swept and in 'set'"),
    ({"grid": {"train.seed": [1]}, "seeds": [0, 1]}, "'train.seed' is set by 'seeds'"),
    ({"grid": {"env.filter_factor": [0.1]}, "eval": {"seconds": 5}}, "'eval': 'seconds' must be at least 10"),
    ({"grid": {"env.filter_factor": [0.1]}, "eval": {"sedes": 5}}, "unknown key 'sedes'; did you mean 'seeds'?"),
    ({"grid": {"env.filter_factor": [0.1]}, "eval": {"vision": "Shut"}}, "no built-in reference"),
    ({"grid": {"env.filter_factor": [0.1]}, "base": "nowhere.json"}, "'base' = 'nowhere.json': no such file"),
    ({"grid": {"env.filter_factor": [0.1]}, "keep_checkpoints": "yes"}, "'keep_checkpoints' must be true or false"),
])
def test_bad_sweep_files_fail_with_a_message_that_names_the_key(base, spec, needle):
    spec = {"base": str(base), **spec}
    with pytest.raises(spec_.SweepError) as e:
        spec_.parse_sweep(spec, base.parent / "bad.json")
    assert needle in str(e.value) and "\n" not in str(e.value)
    assert str(e.value).startswith(str(base.parent / "bad.json"))


def test_a_key_the_trainer_does_not_know_fails_before_anything_is_written(train_exe, base, tmp_path, capsys):
    cases = [({"env.filter_factr": [0.1, 0.2]}, "unknown key 'env.filter_factr'; did you mean 'env.filter_factor'?"),
             ({"env.filter_factor": [0.5, 2.0]}, "point 1 (filter_factor=2-"),
             ({"agent.algorithm": ["ddpg", "sac"]}, "'agent.algorithm'")]
    for grid, needle in cases:
        f = write_sweep(tmp_path, grid=grid, base=str(base), out=str(tmp_path / "out"))
        assert sw.main([str(f)]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and err.startswith("error: ") and needle in err, err
        assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# Evaluation, against an independent computation


def _independent_measures(x_mm, fs):
    """RMS, range, mean velocity, F50 and power below 1 Hz of the low-passed COP after 5 s, written
    out from shared/spec/metrics.md with scipy directly."""
    x = x_mm[int(5 * fs):]
    x = sps.sosfiltfilt(sps.butter(4, 10.0, btype="low", fs=fs, output="sos"), x)
    f, p = sps.welch(x, fs, window="hann", nperseg=int(round(x.size / 2)), detrend="linear")
    band = (f > 0) & (f <= 5.0 * (1 + 1e-9))
    cum = integrate.cumulative_trapezoid(p[band], f[band], initial=0.0)
    below = f[band] <= 1.0 * (1 + 1e-9)
    return {"ap_rms_mm": np.sqrt(np.mean((x - x.mean()) ** 2)), "ap_range_mm": x.max() - x.min(),
            "ap_mean_velocity_mm_s": np.abs(np.diff(x)).sum() / (x.size / fs),
            "ap_f50_hz": f[band][np.argmax(cum >= 0.5 * cum[-1])], "ap_power_below_1hz": cum[below][-1] / cum[-1]}


def test_evaluate_run_measures_a_known_policy_as_an_independent_computation(tmp_path):
    # A hand-made run: its "learned" policy is a PD law (kp 1.3, kd 0.3 m g l), and its config's
    # classical reference is another one (kp 2, kd 0.5), so the cost ratio is known from two simulations.
    run = tmp_path / "run"
    run.mkdir()
    env = {"filter_factor": 0.5, "w_tau": 0.1}  # a torque cost: the linear floor needs one
    (run / "config.json").write_text(json.dumps(
        {"env": env, "agent": {}, "train": {"reference_kp": 2.0, "reference_kd": 0.5}, "output": {}}))
    p = pc.params_from_dict(env)
    mgl = p.mass * p.gravity * p.length
    pc.save_mlp(str(run / "actor_last.txt"), pc.Mlp([{
        "weight": np.array([[-1.3 * mgl / p.tau_max, -0.3 * mgl / p.tau_max]]), "bias": np.zeros(1),
        "activation": "identity"}]))
    got = sw.evaluate_run(run, seeds=3, seconds=40.0)

    seeds = [2000, 2001, 2002]
    policy = [pc.simulate(p, policy=pc.ClassicalController.relative(p, 1.3, 0.3), duration=40.0, seed=s) for s in seeds]
    reference = [pc.simulate(p, policy=pc.ClassicalController.relative(p, 2.0, 0.5), duration=40.0, seed=s)
                 for s in seeds]
    assert got["survival"] == 1.0
    cost = np.mean(np.concatenate([-t.reward for t in policy]))
    assert got["mean_cost"] == pytest.approx(cost, rel=1e-9)
    assert got["cost_vs_classical"] == pytest.approx(cost / np.mean(np.concatenate([-t.reward for t in reference])),
                                                     rel=1e-9)
    # The floor on the same objective: the linearised model's best static linear policy; this PD
    # is a static linear policy of the same observation, so its analytic cost is not below it.
    from pendulum_core.model import linear
    floor = linear.best_static_policy(p, steps=4000).cost  # over the evaluation's runs of 40 s
    model = linear.linearise(p)
    assert got["best_linear_cost"] == pytest.approx(floor, rel=1e-9)
    assert got["cost_vs_best_linear"] == pytest.approx(cost / floor, rel=1e-9)
    pd = linear.pd_policy(model, p, 1.3 * mgl, 0.3 * mgl)
    assert linear.episode_cost(model, pd, 4000, linear.reset_covariance(p)) >= floor
    # Its loop at upright: the PD's own closed loop, from numpy's eigenvalues; a stable one.
    radius = np.max(np.abs(np.linalg.eigvals(model.A + model.B @ np.atleast_2d(pd) @ model.C)))
    assert got["upright_radius"] == pytest.approx(radius, rel=1e-6) and radius < 1 and "upright_radius_ml" not in got
    per_run = [_independent_measures(t.cop * 1e3, t.fs) for t in policy]
    for name in per_run[0]:
        assert got[name] == pytest.approx(np.mean([m[name] for m in per_run]), rel=1e-9), name
    assert got["com_rms_mm"] == pytest.approx(np.mean([np.std(t.com[500:]) * 1e3 for t in policy]), rel=1e-9)
    # Within the group's range: counted from the packaged table's percentiles.
    table = next(t for t in json.loads(BUILTIN.read_text())["tables"]
                 if (t["age_group"], t["vision"], t["surface"]) == ("Young", "Open", "Firm"))
    judged = {k: r for k, r in table["ranges"].items() if r["n_subjects"] >= 2 and k in got}
    assert got["n_measures"] == len(judged) >= 8
    assert got["n_within"] == sum(r["p5"] <= got[k] <= r["p95"] for k, r in judged.items())
    assert all(isinstance(v, (int, float)) for v in got.values())


# ---------------------------------------------------------------------------------------------
# One point: the trainer's exit status, and what an earlier attempt left


def _fake_trainer(tmp_path, body):
    path = tmp_path / "fake_train"
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


def test_run_point_tells_a_killed_trainer_from_a_failed_or_diverged_one(tmp_path):
    run_dir, lock = str(tmp_path / "points" / "p"), str(tmp_path / "lock")
    with pytest.raises(sw.TrainerKilled):
        sw.run_point(_fake_trainer(tmp_path, "kill -KILL $$"), "cfg.json", {}, run_dir, lock, EVAL)
    with pytest.raises(sw.TrainerKilled, match="interrupted"):
        sw.run_point(_fake_trainer(tmp_path, "echo 'interrupted at step 9' >&2; exit 130"), "cfg.json", {}, run_dir, lock, EVAL)
    with pytest.raises(sw.TrainerFailed, match="exit status 1: error: boom"):
        sw.run_point(_fake_trainer(tmp_path, "echo 'error: boom' >&2; exit 1"), "cfg.json", {}, run_dir, lock, EVAL)
    out = sw.run_point(_fake_trainer(tmp_path, "echo 'error: non-finite loss' >&2; exit 3"), "cfg.json", {}, run_dir, lock, EVAL)
    assert out["status"] == "diverged" and out["measures"] == {} and "non-finite" in out["message"]


def test_run_point_replaces_what_an_unfinished_attempt_left_and_nothing_else(train_exe, base, tmp_path):
    s = spec_.parse_sweep({"base": str(base), "grid": {"env.filter_factor": [0.4]}, "out": str(tmp_path / "out")},
                       tmp_path / "s.json")
    point = s.points[0]
    run_dir, lock = s.point_dir(point), str(tmp_path / "lock")
    # Killed mid-training (as SIGKILL would): a run directory without its final files.
    killed = subprocess.run([str(train_exe), *trainer.config_args(s.base, s.overrides(point)), "--run-dir", str(run_dir), "--kill-at-step", "700"],
                            capture_output=True, text=True)
    assert killed.returncode == 137 and not (run_dir / "summary.json").exists()
    out = sw.run_point(str(train_exe), str(s.base), s.overrides(point), str(run_dir), lock, EVAL)
    assert out["status"] == "ok" and out["measures"]["survival"] >= 0
    assert json.loads((run_dir / "summary.json").read_text())["total_steps"] == 1500
    # Killed while the trainer replaced it: no config.json, only the trainer's files. Cleared, retrained.
    for name in ("config.json", "log.jsonl", "timing.jsonl", "summary.json"):
        (run_dir / name).unlink()
    (run_dir / "config.json.tmp").write_text("{")
    out = sw.run_point(str(train_exe), str(s.base), s.overrides(point), str(run_dir), lock, EVAL)
    assert out["status"] == "ok" and (run_dir / "config.json").is_file() and not (run_dir / "config.json.tmp").exists()
    # A directory with someone else's file in it is not the sweep's to delete: the trainer refuses it.
    for f in run_dir.iterdir():
        f.unlink()
    (run_dir / "notes.txt").write_text("mine")
    with pytest.raises(sw.TrainerFailed, match="not a run directory"):
        sw.run_point(str(train_exe), str(s.base), s.overrides(point), str(run_dir), lock, EVAL)
    assert (run_dir / "notes.txt").read_text() == "mine"


# ---------------------------------------------------------------------------------------------
# Sweeps on a local Ray


def test_a_sweep_trains_every_point_writes_the_summary_and_resumes(train_exe, ray_installed, base, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the sweep file's paths are relative to the current directory
    f = write_sweep(tmp_path, grid={"env.filter_factor": [0.3, 0.5, 0.7]})
    out = tmp_path / "out"
    r = run_sweep(tmp_path, f)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("[sweep]")]
    assert "3 points, 0 done, 3 to train" in lines[0] and "2 CPU(s)" in lines[0]
    done = [ln for ln in lines if re.match(r"\[sweep\] \d+/\d+ done \(", ln)]
    assert [ln.split()[1] for ln in done] == ["1/3", "2/3", "3/3"]
    assert "left" in done[0] and "left" not in done[-1]
    res = results(out)
    assert len(res) == 3 and all(v["status"] == "ok" for v in res.values())
    assert not list(out.glob("points/*/checkpoint.pt"))  # a done point keeps no checkpoint by default
    rows = read_csv(out / "summary.csv")
    assert [float(row["env.filter_factor"]) for row in rows] == [0.3, 0.5, 0.7]
    for row in rows:
        measures = res[row["id"]]["measures"]
        assert float(row["survival"]) == measures["survival"]
        assert float(row["cost_vs_classical"]) == pytest.approx(measures["cost_vs_classical"], rel=1e-9)
        assert res[row["id"]]["config"]["env"]["filter_factor"] == float(row["env.filter_factor"])
        assert res[row["id"]]["config"]["train"]["total_steps"] == 1500
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in out.rglob("*.tmp")]

    # Again: nothing to train, nothing touched, no Ray started.
    before = mtimes(out, "result.json"), mtimes(out, "log.jsonl")
    r = run_sweep(tmp_path, f)
    assert r.returncode == 0, r.stderr
    assert "all 3 points of sweep.json are done" in r.stderr and "Ray" not in r.stderr
    assert (mtimes(out, "result.json"), mtimes(out, "log.jsonl")) == before

    # A point killed mid-training, one whose result.json is cut short, and the sweep file grown by
    # one point and reordered: the two damaged points and the new one are trained, the last kept.
    ids = {float(row["env.filter_factor"]): row["id"] for row in rows}
    killed = out / "points" / ids[0.3]
    s = spec_.load_sweep(f)
    r0 = subprocess.run([str(train_exe), *trainer.config_args(s.base, s.overrides(s.points[0])), "--run-dir", str(killed), "--overwrite",
                         "--kill-at-step", "700"], capture_output=True, text=True)
    assert r0.returncode == 137 and not (killed / "result.json").exists()
    (killed / "result.json.tmp").write_text('{"id": "')
    cut = out / "points" / ids[0.5] / "result.json"
    cut.write_text(cut.read_text()[:40])
    kept = mtimes(out, "result.json")[ids[0.7]], mtimes(out, "log.jsonl")[ids[0.7]]
    f = write_sweep(tmp_path, grid={"env.filter_factor": [0.9, 0.7, 0.5, 0.3]})
    r = run_sweep(tmp_path, f)
    assert r.returncode == 0, r.stderr
    assert "4 points, 1 done, 3 to train" in r.stderr
    assert (mtimes(out, "result.json")[ids[0.7]], mtimes(out, "log.jsonl")[ids[0.7]]) == kept
    res = results(out)
    assert len(res) == 4 and all(v["status"] == "ok" for v in res.values())
    evals = [json.loads(ln) for ln in (killed / "log.jsonl").read_text().splitlines()]
    assert [e["step"] for e in evals if e["type"] == "eval"] == [1500]
    assert [float(row["env.filter_factor"]) for row in read_csv(out / "summary.csv")] == [0.9, 0.7, 0.5, 0.3]

    # The base config changed under the done points: stopped, naming the key, nothing trained.
    base.write_text(json.dumps({**SHORT, "train": {**SHORT["train"], "learning_starts": 600}}))
    before = mtimes(out, "result.json")
    r = run_sweep(tmp_path, f)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "was trained with another config (train.learning_starts: 500 then, 600 now)" in r.stderr
    assert mtimes(out, "result.json") == before


def test_a_sweep_killed_mid_point_loses_no_finished_point_and_counts_no_unfinished_one(
        train_exe, ray_installed, base, tmp_path):
    # One worker; the middle point trains long enough to be killed in the middle of it.
    f = write_sweep(tmp_path, list=[{"env.filter_factor": 0.3}, {"env.filter_factor": 0.5, "train.total_steps": 5000},
                                    {"env.filter_factor": 0.7}])
    out = tmp_path / "out"
    proc = start_sweep(tmp_path, f, "--workers", "1")
    try:
        # Killed (SIGKILL, the driver only) while the long point trains.
        long_point = wait_for(lambda: [d for _, d in trainers(out).values() if "total_steps=5000" in d], 120,
                              "the long point's trainer")[0]
        time.sleep(0.5)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        # Ray ends the dead driver's workers, and with them their trainers.
        wait_for(lambda: not trainers(out), 30, "the trainers to stop")
    finally:
        kill_session(proc)
    finished = results(out)
    assert pathlib.Path(long_point).is_dir() and pathlib.Path(long_point).name not in finished
    assert not pathlib.Path(long_point, "result.json").exists()
    kept = mtimes(out, "result.json")

    r = run_sweep(tmp_path, f)
    assert r.returncode == 0, r.stderr
    assert f"3 points, {len(finished)} done, {3 - len(finished)} to train" in r.stderr
    assert {k: v for k, v in mtimes(out, "result.json").items() if k in kept} == kept
    assert len(results(out)) == 3 and len(read_csv(out / "summary.csv")) == 3
    assert json.loads(pathlib.Path(long_point, "summary.json").read_text())["total_steps"] == 5000


def test_sigterm_stops_a_sweep_cleanly(train_exe, ray_installed, base, tmp_path):
    f = write_sweep(tmp_path, grid={"env.filter_factor": [0.3, 0.6]}, set={"train.total_steps": 15000})
    out = tmp_path / "out"
    proc = start_sweep(tmp_path, f, "--workers", "2")
    try:
        wait_for(lambda: trainers(out), 120, "a trainer")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 130
        log = (tmp_path / "sweep.log").read_text()
        assert "interrupted: 0/2 points done; run the same command to go on" in log, log
        # Ray shut down: no trainer, no Ray process left in the sweep's session.
        wait_for(lambda: not trainers(out), 10, "the trainers to stop")
        with pytest.raises(ProcessLookupError):
            os.killpg(proc.pid, 0)
    finally:
        kill_session(proc)
    assert not results(out)


def test_a_worker_or_trainer_killed_mid_point_is_retried_and_the_sweep_finishes(train_exe, ray_installed, base, tmp_path):
    f = write_sweep(tmp_path, grid={"env.filter_factor": [0.3, 0.6]}, set={"train.total_steps": 8000})
    out = tmp_path / "out"
    proc = start_sweep(tmp_path, f, "--workers", "2")
    try:
        running = wait_for(lambda: (lambda t: t if len(t) == 2 else None)(trainers(out)), 120, "two trainers")
        time.sleep(0.5)
        (worker_trainer, (worker, first)), (trainer, (_, second)) = sorted(running.items())
        assert "ray::" in pathlib.Path(f"/proc/{worker}/cmdline").read_text()
        t_kill = time.time()
        os.kill(worker, signal.SIGKILL)  # the Ray worker running the first point
        os.kill(trainer, signal.SIGKILL)  # the second point's trainer, its worker left alive
        proc.wait(timeout=180)
    finally:
        kill_session(proc)
    stderr = (tmp_path / "sweep.log").read_text()
    assert proc.returncode == 0, stderr
    assert "2/2 done" in stderr
    res = results(out)
    assert len(res) == 2 and all(v["status"] == "ok" for v in res.values())
    for run_dir in (first, second):  # each trained again after the kill, to the end
        assert pathlib.Path(run_dir, "config.json").stat().st_mtime > t_kill
        assert json.loads(pathlib.Path(run_dir, "summary.json").read_text())["total_steps"] == 8000


def test_two_sweeps_never_share_an_out_folder(train_exe, base, tmp_path, capsys):
    f = write_sweep(tmp_path, grid={"env.filter_factor": [0.3]}, base=str(base), out=str(tmp_path / "out"))
    fd = sw._lock_sweep(tmp_path / "out")
    try:
        assert sw.main([str(f)]) == 2
        assert "another sweep is running in" in capsys.readouterr().err
    finally:
        os.close(fd)


def test_the_sweep_figure_has_a_column_per_varied_parameter_and_a_row_per_measure(tmp_path):
    from pendulum_core.analysis import plots

    rng = np.random.default_rng(0)
    n = 40
    summary = sw.SweepSummary(
        ids=np.array([f"p{i}" for i in range(n)], dtype=object),
        params={"agent.actor_lr": np.exp(rng.uniform(np.log(3e-5), np.log(3e-4), n)),  # random: a log axis
                "agent.algorithm": np.array(["ddpg", "td3"] * (n // 2), dtype=object),  # categories
                "train.seed": np.zeros(n, dtype=np.int64)},  # one value: no column
        status=np.array(["ok"] * n, dtype=object), wall_s=np.full(n, 30.0),
        measures={"survival": np.r_[np.ones(n - 1), np.nan], "ap_rms_mm": rng.uniform(1, 6, n)},
        labels={"ap_rms_mm": "AP RMS (mm)"}, healthy={"ap_rms_mm": (2.68, 5.75)})
    fig = plots.sweep_measures(summary)
    axes = np.array(fig.axes).reshape(2, 2)
    assert [ax.get_xscale() for ax in axes[1]] == ["log", "linear"]
    assert [t.get_text() for t in axes[1, 1].get_xticklabels()] == ["ddpg", "td3"]
    assert axes[1, 0].get_ylabel() == "AP RMS (mm)" and axes[1, 1].get_xlabel() == "agent.algorithm"
    fig.savefig(tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_shipped_sweep_file_parses_and_has_its_own_out_folder():
    root = pathlib.Path(__file__).resolve().parents[2]
    files = sorted((root / "configs" / "studies").glob("*/sweeps/*.json"))
    assert files
    outs = [spec_.load_sweep(f).out for f in files]
    assert len(set(outs)) == len(outs)
