"""Record the thesis configuration's outputs as golden files, so a refactor can prove that it
changed no number: python tools/record_golden.py [--train build/train] [--out tests/fixtures/golden]

Writes, for configs/thesis.json at seed 0:
- thesis_log.jsonl:     the trainer's log.jsonl, byte for byte;
- thesis_actor_last.txt: the final policy (also drives the trajectory fixtures);
- golden.json:          sha256 of actor_best.txt, actor_last.txt and log.jsonl, and the sha256 of
                        every column (float64 bytes) of fixed simulations: the PD reference and the
                        recorded actor on thesis parameters, an open-loop run with given noise.
tests/trainer/test_golden.py and tests/python/test_golden.py compare against these."""

from __future__ import annotations

import argparse
import hashlib
import json
import pathlib
import shutil
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
THESIS = ROOT / "configs" / "thesis.json"


def sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def trajectory_cases(pc, actor):
    """The fixed simulations whose columns are recorded: name -> Trajectory."""
    cfg = json.loads(THESIS.read_text())
    p = pc.params_from_dict(cfg["env"])
    rng = np.random.default_rng(7)
    n = 3000
    actions = 0.05 * np.sin(np.arange(n) * 0.03) + 0.01 * rng.standard_normal(n)
    xi = rng.standard_normal(n)
    return {
        "pd_seed0": pc.simulate(p, policy=pc.pd_reference(p), duration=60.0, seed=0),
        "pd_seed5": pc.simulate(p, policy=pc.pd_reference(p), duration=60.0, seed=5),
        "actor_seed2000": pc.simulate(p, policy=actor, duration=60.0, seed=2000),
        "open_loop": pc.simulate(p, actions=actions, xi=xi, theta0=0.01, omega0=0.0, stop_on_fall=False),
    }


# The columns a trajectory had when the golden files were first recorded.
COLUMNS = ("t", "theta", "omega", "action", "tau_nc", "tau", "cop", "com", "reward")


def column_hashes(tr) -> dict[str, str]:
    return {c: sha(np.ascontiguousarray(getattr(tr, c), dtype="<f8").tobytes()) for c in COLUMNS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", help="build/train (default: the repository's)")
    ap.add_argument("--out", default=str(ROOT / "tests" / "fixtures" / "golden"))
    args = ap.parse_args(argv)
    import pendulum_core as pc
    from pendulum_core.experiments import trainer

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = pathlib.Path(tmp) / "thesis"
        print(f"[golden] training {THESIS.name} seed 0", file=sys.stderr, flush=True)
        trainer.train(THESIS, run_dir, train=args.train)
        files = {name: sha((run_dir / name).read_bytes()) for name in ("log.jsonl", "actor_best.txt", "actor_last.txt")}
        shutil.copy(run_dir / "log.jsonl", out / "thesis_log.jsonl")
        shutil.copy(run_dir / "actor_last.txt", out / "thesis_actor_last.txt")
    actor = pc.load_mlp(str(out / "thesis_actor_last.txt"))
    trajectories = {name: column_hashes(tr) for name, tr in trajectory_cases(pc, actor).items()}
    golden = {"config": "configs/thesis.json", "seed": 0, "files": files, "trajectories": trajectories}
    (out / "golden.json").write_text(json.dumps(golden, indent=2) + "\n")
    print(f"[golden] wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
