"""./build/train end to end: outputs, determinism, kill and resume, bad input, NaNs."""

import json
import os
import subprocess

import numpy as np
import pytest

import pendulum_core as pc

SHORT = {
    "agent": {"batch_size": 64, "buffer_size": 5000},
    "train": {"total_steps": 3000, "learning_starts": 500, "eval_every": 1000, "eval_episodes": 2,
              "eval_seconds": 10.0, "checkpoint_every": 1000},
    "output": {"progress": False},
}


def run(train_exe, *args, cwd=None):
    return subprocess.run([str(train_exe), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)


def write_config(path, overrides=None):
    cfg = json.loads(json.dumps(SHORT))
    for section, values in (overrides or {}).items():
        cfg.setdefault(section, {}).update(values)
    path.write_text(json.dumps(cfg))
    return path


def kill_and_resume(train_exe, cfg, run_dir, kill_at):
    """Trains cfg into run_dir, stopped at step kill_at as SIGKILL would, then resumes it."""
    killed = run(train_exe, "--config", cfg, "--run-dir", run_dir, "--kill-at-step", kill_at)
    assert killed.returncode == 137
    resumed = run(train_exe, "--resume", run_dir)
    assert resumed.returncode == 0, resumed.stderr
    return resumed


def records(run_dir):
    return [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def smoke_run(train_exe, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("smoke")
    cfg = write_config(tmp / "cfg.json")
    result = run(train_exe, "--config", cfg, "--run-dir", tmp / "run")
    assert result.returncode == 0, result.stderr
    return tmp / "run", result


def test_smoke_run_writes_well_formed_outputs(smoke_run):
    run_dir, result = smoke_run
    for name in ("config.json", "log.jsonl", "timing.jsonl", "actor_best.txt", "actor_last.txt",
                 "checkpoint.pt", "summary.json"):
        assert (run_dir / name).is_file(), name
    assert not list(run_dir.glob("*.tmp"))
    recs = records(run_dir)
    assert recs[0]["type"] == "reference" and recs[0]["survival"] == 1.0 and recs[0]["mean_cost"] > 0
    evals = [r for r in recs if r["type"] == "eval"]
    episodes = [r for r in recs if r["type"] == "episode"]
    assert [e["step"] for e in evals] == [1000, 2000, 3000]
    assert episodes and all(e["length"] >= 1 and e["return"] <= 0 for e in episodes)
    assert all(0 <= e["survival"] <= 1 and np.isfinite(e["mean_cost"]) for e in evals)
    # The resolved config is complete and the trainer's own dump parses to it.
    cfg = json.loads((run_dir / "config.json").read_text())
    assert cfg["train"]["total_steps"] == 3000 and cfg["env"]["filter_factor"] == 0.83
    # The actor file drives the core from Python without torch.
    actor = pc.load_mlp(str(run_dir / "actor_last.txt"))
    assert actor.input_dim == 2 and actor.output_dim == 1 and actor.odd
    tr = pc.simulate(pc.params_from_dict(cfg["env"]), policy=actor, duration=2.0)
    assert np.all(np.abs(tr.action) <= 1.0)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["total_steps"] == 3000 and summary["peak_rss_mb"] > 0


def test_same_config_same_log(train_exe, smoke_run, tmp_path):
    run_dir, _ = smoke_run
    cfg = write_config(tmp_path / "cfg.json")
    result = run(train_exe, "--config", cfg, "--run-dir", tmp_path / "again")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "again" / "log.jsonl").read_bytes() == (run_dir / "log.jsonl").read_bytes()
    assert (tmp_path / "again" / "actor_last.txt").read_bytes() == (run_dir / "actor_last.txt").read_bytes()
    other = write_config(tmp_path / "other.json", {"train": {"seed": 1}})
    result = run(train_exe, "--config", other, "--run-dir", tmp_path / "other")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "other" / "log.jsonl").read_bytes() != (run_dir / "log.jsonl").read_bytes()


@pytest.mark.parametrize("kill_at", [1500, 2000])
def test_killed_run_resumes_to_the_same_result(train_exe, smoke_run, tmp_path, kill_at):
    run_dir, _ = smoke_run
    cfg = write_config(tmp_path / "cfg.json")
    resumed = kill_and_resume(train_exe, cfg, tmp_path / "run", kill_at)
    assert "resuming" in resumed.stderr
    assert (tmp_path / "run" / "log.jsonl").read_bytes() == (run_dir / "log.jsonl").read_bytes()
    assert (tmp_path / "run" / "actor_last.txt").read_bytes() == (run_dir / "actor_last.txt").read_bytes()


def test_prioritized_nstep_td3_options_run(train_exe, tmp_path):
    cfg = write_config(tmp_path / "cfg.json", {
        "agent": {"prioritized": True, "n_step": 3, "algorithm": "td3", "normalization": "layer",
                  "grad_clip": 1.0, "exploration": "ou", "actor_weight_decay": 1e-4},
        "env": {"observe_torque": True},
        "train": {"total_steps": 1200},
    })
    kill_and_resume(train_exe, cfg, tmp_path / "run", 1100)
    straight = run(train_exe, "--config", cfg, "--run-dir", tmp_path / "straight")
    assert straight.returncode == 0, straight.stderr
    assert (tmp_path / "run" / "log.jsonl").read_bytes() == (tmp_path / "straight" / "log.jsonl").read_bytes()
    assert pc.load_mlp(str(tmp_path / "run" / "actor_last.txt")).input_dim == 3


def test_batch_norm_agent_trains_exports_and_resumes(train_exe, tmp_path):
    # Batch norm's integer buffer (num_batches_tracked) is copied into the target networks,
    # not interpolated; the exported actor has the eval-mode statistics folded in.
    cfg = write_config(tmp_path / "cfg.json", {
        "agent": {"normalization": "batch", "algorithm": "td3"},
        "train": {"total_steps": 1200, "eval_every": 600},
    })
    straight = run(train_exe, "--config", cfg, "--run-dir", tmp_path / "straight")
    assert straight.returncode == 0, straight.stderr
    evals = [r for r in records(tmp_path / "straight") if r["type"] == "eval"]
    assert [e["step"] for e in evals] == [600, 1200] and evals[-1]["updates"] == 700
    actor = pc.load_mlp(str(tmp_path / "straight" / "actor_last.txt"))
    assert actor.input_dim == 2 and actor.output_dim == 1 and actor.odd
    kill_and_resume(train_exe, cfg, tmp_path / "run", 1100)
    for name in ("log.jsonl", "actor_last.txt", "actor_best.txt"):
        assert (tmp_path / "run" / name).read_bytes() == (tmp_path / "straight" / name).read_bytes(), name


def _assert_clean_failure(result, *needles):
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_bad_input_fails_with_one_line_and_touches_nothing(train_exe, tmp_path):
    cases = [
        ({"agent": {"actor_lrr": 1e-3}}, ("agent.actor_lrr", "did you mean 'agent.actor_lr'")),
        ({"train": {"total_steps": "many"}}, ("train.total_steps", "integer")),
        ({"agent": {"gamma": 1.5}}, ("agent.gamma",)),
        ({"env": {"filter_factor": 2.0}}, ("env.filter_factor",)),
    ]
    for i, (cfg, needles) in enumerate(cases):
        path = tmp_path / f"bad{i}.json"
        path.write_text(json.dumps(cfg))
        result = run(train_exe, "--config", path, "--run-dir", tmp_path / f"run{i}")
        _assert_clean_failure(result, *needles)
        assert not (tmp_path / f"run{i}").exists()
    _assert_clean_failure(run(train_exe, "--config", tmp_path / "missing.json"), "missing.json")
    # An existing run directory is neither reused nor overwritten.
    existing = tmp_path / "existing"
    existing.mkdir()
    (existing / "keep.txt").write_text("mine")
    good = write_config(tmp_path / "good.json")
    _assert_clean_failure(run(train_exe, "--config", good, "--run-dir", existing), "already exists", "--overwrite")
    assert [p.name for p in existing.iterdir()] == ["keep.txt"]
    _assert_clean_failure(run(train_exe, "--resume", tmp_path / "nowhere"), "nowhere")


def _tree(path):
    return {str(p.relative_to(path)): (p.read_bytes() if p.is_file() else None) for p in sorted(path.rglob("*"))}


def test_overwrite_replaces_a_run_directory_and_nothing_else(train_exe, smoke_run, tmp_path):
    good = write_config(tmp_path / "good.json", {"train": {"total_steps": 1000}})
    # Not run directories: no config.json, a config.json that is not JSON, one that lacks a section.
    cases = {"plain": {"keep.txt": "mine", "sub/notes.txt": "also mine"},
             "not_json": {"config.json": "{not json", "keep.txt": "mine"},
             "partial": {"config.json": json.dumps({"env": {}, "agent": {}, "train": {}}), "keep.txt": "mine"},
             "wrong_type": {"config.json": json.dumps({"env": {}, "agent": {}, "train": {}, "output": 1})}}
    for name, files in cases.items():
        d = tmp_path / name
        for rel, text in files.items():
            (d / rel).parent.mkdir(parents=True, exist_ok=True)
            (d / rel).write_text(text)
        before = _tree(d)
        result = run(train_exe, "--config", good, "--run-dir", d, "--overwrite")
        _assert_clean_failure(result, "not a run directory", str(d))
        assert _tree(d) == before, name
    # A real run directory is replaced: its old files are gone, the new run's are there.
    import shutil
    old = tmp_path / "old_run"
    shutil.copytree(smoke_run[0], old)
    (old / "stale.txt").write_text("from before")
    result = run(train_exe, "--config", good, "--run-dir", old, "--overwrite")
    assert result.returncode == 0, result.stderr
    assert not (old / "stale.txt").exists()
    assert json.loads((old / "config.json").read_text())["train"]["total_steps"] == 1000
    assert [r["step"] for r in records(old) if r["type"] == "eval"] == [1000]


def test_values_outside_the_physical_ranges_fail_before_anything_is_written(train_exe, tmp_path):
    # Both passed validation once, and the runs died later: at the first step (exit 1) and at
    # the first update (exit 3).
    cases = [("env.omega0_max=1e308", "'env.omega0_max' = 1e+308: must be in [0, 10]"),
             ("agent.obs_scale_omega=1e308", "'agent.obs_scale_omega' = 1e+308: must be in (0, 10000]")]
    cfg = write_config(tmp_path / "cfg.json")
    for i, (setting, message) in enumerate(cases):
        run_dir = tmp_path / f"run{i}"
        _assert_clean_failure(run(train_exe, "--config", cfg, "--set", setting, "--run-dir", run_dir), message)
        assert not run_dir.exists()
        key, value = setting.split("=")
        section, name = key.split(".")
        path = write_config(tmp_path / f"bad{i}.json", {section: {name: float(value)}})
        _assert_clean_failure(run(train_exe, "--config", path, "--run-dir", run_dir), message, str(path))
        assert not run_dir.exists()


def test_dump_config_prints_every_default(train_exe):
    result = run(train_exe, "--dump-config")
    assert result.returncode == 0
    cfg = json.loads(result.stdout)
    assert set(cfg) == {"env", "agent", "train", "output", "context"}
    assert cfg["context"] == {"fields": [], "low": [], "high": [], "log": []}  # off by default
    assert set(cfg["env"]) == set(pc.param_names())
    assert cfg["agent"]["termination_penalty"] == 0.0 and "alive_bonus" in cfg["agent"]


def test_non_finite_losses_stop_the_run_and_keep_the_checkpoint(train_exe, tmp_path):
    # The ranges keep every config's losses finite: a NaN reward stored at step 1500 stands
    # for a run that diverged.
    cfg = write_config(tmp_path / "cfg.json", {
        "train": {"total_steps": 3000, "learning_starts": 1000, "checkpoint_every": 1000},
    })
    result = run(train_exe, "--config", cfg, "--run-dir", tmp_path / "run", "--nan-reward-at-step", 1500)
    assert result.returncode == 3, result.stderr
    assert "non-finite" in result.stderr
    assert "Last good checkpoint: step 1000" in result.stderr
    assert (tmp_path / "run" / "checkpoint.pt").is_file()


def test_shipped_default_config_is_the_fitted_young_adult(train_exe):
    """configs/default.json is the young-adult preset (fitted to people, with its classical PD)
    and the fitted recipe (the efference copy, the learned fit's reward weights, TD3's
    settings); every other field is the spec's default, and the reference is the preset's PD."""
    import pathlib
    root = pathlib.Path(__file__).resolve().parents[2]
    shipped = json.loads((root / "configs" / "default.json").read_text())
    resolved = json.loads(run(train_exe, "--config", root / "configs" / "default.json", "--dump-config").stdout)
    spec = json.loads(run(train_exe, "--dump-config").stdout)
    preset = json.loads((root / "configs" / "presets" / "young_adult.json").read_text())
    recipe = json.loads((root / "configs" / "recipes" / "td3_fitted.json").read_text())
    assert shipped["env"] == {"preset": "young_adult"} and shipped["recipe"] == "td3_fitted"
    assert recipe["env"] == {"observe_efference": True, "w_omega": 0.045, "w_tau": 0.123}
    assert resolved["env"] == {**spec["env"], **preset["env"], **recipe["env"]}
    assert resolved["agent"] == {**spec["agent"], **recipe["agent"]}
    gains = {f"reference_{k}": v for k, v in preset["controller"].items()}
    assert resolved["train"] == {**spec["train"], **gains, **recipe["train"]}
    for gain in ("kp", "kd"):
        assert f"{preset['controller'][gain]:.4g}" in preset["description"]


def test_resuming_a_finished_run_changes_nothing(train_exe, smoke_run, tmp_path):
    import shutil
    run_dir = tmp_path / "done"
    shutil.copytree(smoke_run[0], run_dir)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    result = run(train_exe, "--resume", run_dir)
    assert result.returncode == 0 and "already complete" in result.stderr
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before


def test_sigterm_saves_a_checkpoint_that_resumes(train_exe, smoke_run, tmp_path):
    import signal
    import time
    cfg = write_config(tmp_path / "cfg.json", {"train": {"total_steps": 200000, "checkpoint_every": 0}})
    proc = subprocess.Popen([str(train_exe), "--config", str(cfg), "--run-dir", str(tmp_path / "run")],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (tmp_path / "run" / "log.jsonl").exists() or '"eval"' not in (tmp_path / "run" / "log.jsonl").read_text():
        assert time.time() < deadline and proc.poll() is None
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "checkpoint saved" in err
    assert (tmp_path / "run" / "checkpoint.pt").is_file()


def test_delayed_model_with_efference_copy_trains_and_resumes(train_exe, tmp_path):
    cfg = write_config(tmp_path / "cfg.json", {
        "env": {"preset": "delayed", "observe_efference": True, "sensory_noise_theta": 1e-4},
        "agent": {"critic_state": True, "termination_penalty": 10.0},
        "train": {"total_steps": 2000, "reference_kp": 1.4, "reference_kd": 0.65, "reference_ki": 0.05},
    })
    run_dir, straight = tmp_path / "run", tmp_path / "straight"
    kill_and_resume(train_exe, cfg, run_dir, 1500)
    result = run(train_exe, "--config", cfg, "--run-dir", straight)
    assert result.returncode == 0, result.stderr
    assert (run_dir / "log.jsonl").read_bytes() == (straight / "log.jsonl").read_bytes()
    assert (run_dir / "actor_last.txt").read_bytes() == (straight / "actor_last.txt").read_bytes()
    ref = records(run_dir)[0]
    assert ref["controller"] == "pid" and ref["ki_over_mgl_per_s"] == 0.05 and ref["survival"] == 1.0
    resolved = json.loads((run_dir / "config.json").read_text())
    assert "preset" not in resolved["env"] and resolved["env"]["muscle_time_constant"] == 0.1
    actor = pc.load_mlp(str(run_dir / "actor_last.txt"))
    assert actor.input_dim == 2 + 15
    tr = pc.simulate(pc.params_from_dict(resolved["env"]), policy=actor, duration=2.0)
    assert len(tr.t) > 0


def test_set_overrides_one_run_like_a_config_file(train_exe, smoke_run, tmp_path):
    """A run with --set is the run of a config file that holds the same values."""
    cfg = write_config(tmp_path / "cfg.json")
    sets = ["env.filter_factor=0.35", "agent.actor_lr=3e-4", "train.total_steps=2000"]
    args = [a for s in sets for a in ("--set", s)]
    by_set = run(train_exe, "--config", cfg, *args, "--run-dir", tmp_path / "by_set")
    assert by_set.returncode == 0, by_set.stderr
    by_file = write_config(tmp_path / "file.json", {"env": {"filter_factor": 0.35}, "agent": {"actor_lr": 3e-4},
                                                     "train": {"total_steps": 2000}})
    assert run(train_exe, "--config", by_file, "--run-dir", tmp_path / "by_file").returncode == 0
    configs = [json.loads((tmp_path / d / "config.json").read_text()) for d in ("by_set", "by_file")]
    for c in configs:
        del c["output"]["run_dir"]
    assert configs[0] == configs[1]
    assert (tmp_path / "by_set" / "log.jsonl").read_text() == (tmp_path / "by_file" / "log.jsonl").read_text()
    dumped = json.loads(run(train_exe, "--config", cfg, *args, "--dump-config").stdout)
    assert (dumped["env"]["filter_factor"], dumped["agent"]["actor_lr"]) == (0.35, 3e-4)
    # Bad overrides fail like bad files: one line naming the key, nothing written.
    for bad, needle in (("env.filter_factr=0.1", "did you mean 'env.filter_factor'"),
                        ("agent.gamma=1.5", "agent.gamma"), ("gamma=0.9", "SECTION.KEY=VALUE")):
        _assert_clean_failure(run(train_exe, "--config", cfg, "--set", bad, "--run-dir", tmp_path / "bad"), needle)
        assert not (tmp_path / "bad").exists()
    _assert_clean_failure(run(train_exe, "--resume", smoke_run[0], "--set", "agent.tau=0.01"), "--resume")


def test_the_package_command_starts_the_trainer(train_exe, tmp_path):
    """python -m pendulum_core train ARGS is build/train ARGS, exit status included."""
    import sys

    cfg = write_config(tmp_path / "cfg.json")
    via = lambda *args: subprocess.run([sys.executable, "-m", "pendulum_core", "train", *map(str, args)],  # noqa: E731
                                       capture_output=True, text=True, timeout=120)
    direct = run(train_exe, "--config", cfg, "--dump-config")
    ours = via("--config", cfg, "--dump-config")
    assert ours.returncode == 0 and ours.stdout == direct.stdout and json.loads(ours.stdout)["train"]["total_steps"] == 3000
    bad = via("--config", cfg, "--set", "agent.gama=0.9")
    assert bad.returncode == 2 and "agent.gama" in bad.stderr


def test_the_package_command_gives_each_evaluation_against_the_floor_and_resumes(train_exe, tmp_path):
    """With a torque cost, python -m pendulum_core train passes the linearised model's floor over
    eval_seconds (model.linear.runs_floor) as train.cost_floor: each eval record's cost_vs_floor is
    its mean cost over it. A killed run resumes through the same command (a resumed run keeps its
    config, floor included). Without a torque cost there is no floor and no such key."""
    import sys

    from pendulum_core.model.linear import runs_floor
    from pendulum_core.model.params import params_from_dict

    cfg = write_config(tmp_path / "cfg.json", {"env": {"w_tau": 0.1}})
    via = lambda *args: subprocess.run([sys.executable, "-m", "pendulum_core", "train", *map(str, args)],  # noqa: E731
                                       capture_output=True, text=True, timeout=300)
    run_dir = tmp_path / "run"
    killed = via("--config", cfg, "--run-dir", run_dir, "--kill-at-step", 1500)
    assert killed.returncode == 137 and "cost floor:" in killed.stderr
    resumed = via("--resume", run_dir)
    assert resumed.returncode == 0, resumed.stderr
    config = json.loads((run_dir / "config.json").read_text())
    floor = runs_floor(params_from_dict(config["env"]), 10.0)
    assert config["train"]["cost_floor"] == pytest.approx(floor, rel=1e-12)
    evals = [json.loads(line) for line in (run_dir / "log.jsonl").read_text().splitlines() if '"eval"' in line]
    assert len(evals) == 3
    for e in evals:
        assert e["cost_vs_floor"] == pytest.approx(e["mean_cost"] / floor, rel=1e-8)
    plain = via("--config", write_config(tmp_path / "plain.json"), "--run-dir", tmp_path / "plain")
    assert plain.returncode == 0 and "cost floor:" not in plain.stderr
    assert "cost_vs_floor" not in (tmp_path / "plain" / "log.jsonl").read_text()


def test_the_random_phase_can_act_with_the_initial_policy_and_its_noise(train_exe, tmp_path):
    """train.random_phase: uniform actions change the command by 0.82 on average (E (u - u')^2 =
    2/3 in action units), which a cost on the change (env.w_rate) turns into a loss of
    w_rate * 2/3 a step; the initial actor plus OU noise changes it by sigma sqrt(dt) a step."""
    w_rate = 100.0
    per_step = {}
    for phase in ("uniform", "policy_noise"):
        cfg = write_config(tmp_path / f"{phase}.json", {
            "env": {"w_rate": w_rate},
            "agent": {"exploration": "ou", "exploration_sigma": 0.01},
            "train": {"total_steps": 1100, "learning_starts": 1000, "eval_every": 1100, "eval_episodes": 1,
                      "random_phase": phase}})
        result = run(train_exe, "--config", cfg, "--run-dir", tmp_path / phase)
        assert result.returncode == 0, result.stderr
        episodes = [r for r in records(tmp_path / phase) if r["type"] == "episode" and r["step"] <= 1000]
        assert episodes
        per_step[phase] = sum(r["return"] for r in episodes) / sum(r["length"] for r in episodes)
    assert per_step["uniform"] == pytest.approx(-w_rate * 2 / 3, rel=0.15)
    assert -0.01 * w_rate < per_step["policy_noise"] < 0
    assert json.loads(run(train_exe, "--dump-config").stdout)["train"]["random_phase"] == "uniform"


def test_the_actor_can_start_as_the_best_static_linear_policy(train_exe, tmp_path):
    """train.init_policy best_static: python -m pendulum_core train fills in train.init_gain, the
    linearised model's best static linear policy (model.linear.runs_optimum); the exported actor's
    gain at upright is that gain, and until train.actor_starts only the critic learns, so every
    evaluation before it runs that policy: the core's simulation of the linear controller on the
    evaluation's seeds costs the same. The trainer refuses best_static without a gain, and a gain
    without best_static."""
    import sys

    from pendulum_core.model import linear
    from pendulum_core.model.params import params_from_dict

    cfg = write_config(tmp_path / "cfg.json", {"env": {"w_tau": 0.1, "observe_efference": True},
                                               "train": {"init_policy": "best_static", "actor_starts": 2000}})
    run_dir = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "pendulum_core", "train", "--config", cfg, "--run-dir", run_dir],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "initial policy: the best static linear policy" in r.stderr
    config = json.loads((run_dir / "config.json").read_text())
    p = params_from_dict(config["env"])
    K = np.atleast_2d(linear.runs_optimum(p, 10.0).K)
    assert np.allclose(config["train"]["init_gain"], K.ravel(), rtol=1e-12)
    evals = [e for e in records(run_dir) if e["type"] == "eval"]
    before = [e for e in evals if e["step"] <= 2000]
    assert len(before) == 2 and before[0]["mean_cost"] == before[1]["mean_cost"]
    simulated = [pc.simulate(p, policy=linear.static_controller(K), duration=10.0, seed=1000000 + i)
                 for i in range(2)]
    cost = np.mean(np.concatenate([-t.reward for t in simulated]))
    assert before[0]["mean_cost"] == pytest.approx(cost, rel=0.01)
    actor = pc.load_mlp(str(run_dir / "actor_best.txt"))
    assert np.allclose(linear.policy_gain(actor.forward, p.observation_dim), K, rtol=1e-4, atol=1e-7)

    refused = run(train_exe, "--config", cfg, "--run-dir", tmp_path / "direct")
    assert refused.returncode == 2 and "train.init_gain" in refused.stderr and not (tmp_path / "direct").exists()
    stray = write_config(tmp_path / "stray.json", {"train": {"init_gain": [0.0] * p.observation_dim}})
    refused = run(train_exe, "--config", stray, "--run-dir", tmp_path / "stray")
    assert refused.returncode == 2 and "train.init_policy" in refused.stderr


def test_deliver_best_hands_over_the_policy_of_the_best_evaluation(train_exe, tmp_path):
    """train.deliver only chooses the delivered policy: the training (its log) is the same. With
    best, the run's policy (what load_run, the report and sweeps read) is the one of the evaluation
    that survived most and then cost least, found here from the log; simulated on the trainer's
    evaluation seeds it costs what that evaluation logged. A value outside last/best is refused."""
    from pendulum_core.experiments.runs import load_run

    dirs = {}
    for deliver in ("last", "best"):
        cfg = write_config(tmp_path / f"{deliver}.json", {"train": {"eval_every": 500, "deliver": deliver}})
        dirs[deliver] = tmp_path / deliver
        result = run(train_exe, "--config", cfg, "--run-dir", dirs[deliver])
        assert result.returncode == 0, result.stderr
        assert f"the delivered policy (actor_{deliver}.txt" in result.stderr
    assert (dirs["best"] / "log.jsonl").read_bytes() == (dirs["last"] / "log.jsonl").read_bytes()
    evals = [r for r in records(dirs["best"]) if r["type"] == "eval"]
    assert len(evals) == 6
    best = evals[0]
    for e in evals[1:]:
        if (e["survival"], -e["mean_cost"]) > (best["survival"], -best["mean_cost"]):
            best = e
    summary = json.loads((dirs["best"] / "summary.json").read_text())
    assert summary["delivered"] == "actor_best.txt" and summary["best"]["step"] == best["step"]
    assert load_run(dirs["last"]).actor_file.name == "actor_last.txt"
    run_best = load_run(dirs["best"])
    assert run_best.actor_file.name == "actor_best.txt"
    t = run_best.config["train"]
    n = int(round(t["eval_seconds"] / run_best.params.dt))
    costs, steps, fell = 0.0, 0, 0
    for e in range(t["eval_episodes"]):
        tr = pc.simulate(run_best.params, policy=run_best.actor, n_steps=n, seed=t["eval_seed"] + e)
        costs -= tr.reward.sum()
        steps += len(tr.reward)
        fell += len(tr.reward) < n
    assert best["mean_cost"] == pytest.approx(costs / steps, rel=1e-8)
    assert best["survival"] == 1 - fell / t["eval_episodes"]
    bad = write_config(tmp_path / "bad.json", {"train": {"deliver": "first"}})
    _assert_clean_failure(run(train_exe, "--config", bad, "--run-dir", tmp_path / "bad"), "train.deliver")
    assert not (tmp_path / "bad").exists()
