"""A learned fit: each candidate trains with build/train, then is scored like a
classical one."""

import json

import pytest

import pendulum_core as pc
from pendulum_core.experiments import fit

pytest.importorskip("cma", reason="cma is the optional extra 'sweep'")

TINY = {"env": {"preset": "delayed", "observe_efference": True},
        "agent": {"algorithm": "td3", "batch_size": 64, "buffer_size": 5000, "termination_penalty": 10.0},
        "train": {"total_steps": 1200, "learning_starts": 600, "eval_every": 1200, "eval_episodes": 1,
                  "eval_seconds": 10.0, "checkpoint_every": 0}}


def test_each_candidate_trains_its_own_controller(train_exe, tmp_path):
    p = pc.make_params(preset="delayed")
    person = fit.simulated_target(p, pc.ClassicalController.relative(p, 1.3, 0.6), seeds=(7,), seconds=20.0)
    free = (fit.FreeParameter("w_omega", 0.01, 1.0, True), fit.FreeParameter("agent.smooth_temporal", 0.3, 30.0, True))
    problem = fit.Problem("learned", TINY, free, person.profile, seeds=(1,), seconds=20.0, train_exe=str(train_exe),
                          work_dir=str(tmp_path / "candidates"))
    result = fit.minimise(problem, max_evals=2, popsize=2)
    assert len(result.history) == 2
    for row in result.history:
        run = tmp_path / "candidates" / row["candidate"]
        config = json.loads((run / "config.json").read_text())
        # the candidate's values reached the trainer, and its replay buffer was not kept
        assert config["env"]["w_omega"] == pytest.approx(row["w_omega"])
        assert config["agent"]["smooth_temporal"] == pytest.approx(row["agent.smooth_temporal"])
        assert (run / "actor_last.txt").is_file() and not (run / "checkpoint.pt").exists()
    best = result.config
    assert best["agent"]["smooth_temporal"] == result.best["agent.smooth_temporal"]
    # The score is the trained actor's: re-scoring it gives the same distance.
    row = min(result.history, key=lambda r: r["distance"])
    actor = pc.load_mlp(str(tmp_path / "candidates" / row["candidate"] / "actor_last.txt"))
    again = fit.score(pc.params_from_dict(best["env"]), actor, person.profile, seeds=(1,), seconds=20.0)
    assert again.distance == pytest.approx(row["distance"], rel=1e-12)


def test_training_seeds_score_the_mean_of_their_distances(train_exe, tmp_path):
    p = pc.make_params(preset="delayed")
    person = fit.simulated_target(p, pc.ClassicalController.relative(p, 1.3, 0.6), seeds=(7,), seconds=20.0)
    problem = fit.Problem("learned", TINY, (fit.FreeParameter("w_omega", 0.01, 1.0, True),), person.profile,
                          seeds=(1,), seconds=20.0, train_exe=str(train_exe), work_dir=str(tmp_path / "c"),
                          train_seeds=(3, 4))
    e = problem.evaluate([0.5], "x")
    distances = []
    for seed in (3, 4):
        run = tmp_path / "c" / f"x-s{seed}"
        assert json.loads((run / "config.json").read_text())["train"]["seed"] == seed
        actor = pc.load_mlp(str(run / "actor_last.txt"))
        params = pc.params_from_dict(problem.config(problem.values([0.5]))["env"])
        distances.append(fit.score(params, actor, person.profile, seeds=(1,), seconds=20.0).distance)
    assert e.distance == pytest.approx(sum(distances) / 2, rel=1e-12)
    actors = [(tmp_path / "c" / f"x-s{seed}" / "actor_last.txt").read_text() for seed in (3, 4)]
    assert actors[0] != actors[1]  # two seeds, two controllers
