"""The trainer on the two-axis model: configs/studies/two_axes/default_2d.json trains end to
end on a tiny budget; the actor takes both axes' observations, gives two actions, is odd per
axis, and runs in simulate; resume reproduces the run."""

import json
import pathlib

import numpy as np
import pytest

import pendulum_core as pc
from test_train_cli import SHORT, records, run

ROOT = pathlib.Path(__file__).resolve().parents[2]


def tiny_2d(tmp_path, **train):
    cfg = json.loads((ROOT / "configs" / "studies" / "two_axes" / "default_2d.json").read_text())
    for section, values in SHORT.items():
        cfg.setdefault(section, {}).update(values)
    cfg["train"].update({"total_steps": 1500, "learning_starts": 500, "eval_every": 500, **train})
    path = tmp_path / "cfg.json"
    path.write_text(json.dumps(cfg))
    return path


@pytest.fixture(scope="module")
def run_2d(train_exe, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("two_axes")
    cfg = tiny_2d(tmp)
    result = run(train_exe, "--config", cfg, "--run-dir", tmp / "run")
    assert result.returncode == 0, result.stderr
    return tmp, cfg


def test_a_two_axis_config_trains_end_to_end(run_2d):
    tmp, _ = run_2d
    recs = records(tmp / "run")
    ref = recs[0]
    assert ref["type"] == "reference" and "kp_ml_over_mgl" in ref and ref["survival"] == 1.0
    assert sum(r["type"] == "eval" for r in recs) == 3
    config = json.loads((tmp / "run" / "config.json").read_text())
    p = pc.params_from_dict(config["env"])
    assert p.ml_axis and p.action_dim == 2
    actor = pc.load_mlp(str(tmp / "run" / "actor_last.txt"))
    assert actor.input_dim == p.observation_dim and actor.output_dim == 2
    tr = pc.simulate(p, policy=actor, duration=8, seed=0)
    assert tr.action_ml.shape == tr.action.shape and np.any(tr.action_ml != 0)
    # Odd per axis: mirroring the ML part of the observation flips the ML action only.
    k = p.axis_observation_dim
    s = np.random.default_rng(0).normal(scale=0.01, size=p.observation_dim)
    m = s.copy()
    m[k:] *= -1
    a, b = actor.forward(s), actor.forward(m)
    np.testing.assert_allclose(b, [a[0], -a[1]], rtol=1e-12, atol=1e-15)
    assert abs(a[1]) > 0


def test_two_axis_resume_is_byte_identical(train_exe, run_2d):
    tmp, cfg = run_2d
    killed = run(train_exe, "--config", cfg, "--run-dir", tmp / "resumed", "--kill-at-step", 1100)
    assert killed.returncode == 137
    resumed = run(train_exe, "--resume", tmp / "resumed")
    assert resumed.returncode == 0, resumed.stderr
    assert (tmp / "resumed" / "log.jsonl").read_bytes() == (tmp / "run" / "log.jsonl").read_bytes()
    assert (tmp / "resumed" / "actor_last.txt").read_bytes() == (tmp / "run" / "actor_last.txt").read_bytes()


def test_the_privileged_critic_trains_on_two_axes_and_resumes(train_exe, tmp_path):
    cfg = json.loads(tiny_2d(tmp_path).read_text())
    cfg["agent"]["critic_state"] = True
    path = tmp_path / "privileged.json"
    path.write_text(json.dumps(cfg))
    straight = run(train_exe, "--config", path, "--run-dir", tmp_path / "run")
    assert straight.returncode == 0, straight.stderr
    killed = run(train_exe, "--config", path, "--run-dir", tmp_path / "resumed", "--kill-at-step", 1100)
    assert killed.returncode == 137
    resumed = run(train_exe, "--resume", tmp_path / "resumed")
    assert resumed.returncode == 0, resumed.stderr
    assert (tmp_path / "resumed" / "log.jsonl").read_bytes() == (tmp_path / "run" / "log.jsonl").read_bytes()
