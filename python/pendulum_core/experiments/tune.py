"""The best classical controller for a trainer config's model, under the trainer's own
evaluation (train.eval_seed, eval_episodes, eval_seconds): prints the gains to use as
train.reference_kp/kd/ki, and the cost of the config's present reference.

Usage: python -m pendulum_core tune configs/studies/delayed/delayed.json [--integral]"""

from __future__ import annotations

import argparse
import json
import sys

from ..model.classical import evaluate, tune_gains
from ..model.params import params_from_dict
from . import trainer
from .runs import reference_controller


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core tune", description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--integral", action="store_true", help="also fit an integral gain")
    ap.add_argument("--train", help="build/train, which resolves the config (default: the repository's)")
    args = ap.parse_args(argv)
    # The trainer resolves the config, so presets and defaults are exactly its own.
    try:
        cfg = trainer.resolve(args.config, train=args.train)
    except trainer.TrainerError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    p = params_from_dict(cfg["env"])
    t = cfg["train"]
    seeds = range(t["eval_seed"], t["eval_seed"] + t["eval_episodes"])
    present = evaluate(p, reference_controller(cfg, p), seeds=seeds, seconds=t["eval_seconds"])
    tuned = tune_gains(p, seeds=seeds, seconds=t["eval_seconds"], integral=args.integral)
    print(f"config {args.config}: present reference kp {t['reference_kp']}, kd {t['reference_kd']}, "
          f"ki {t['reference_ki']}: cost {present.mean_cost:.4g}, survival {present.survival:.0%}")
    print(f"grid: {tuned.grid_survived} of {tuned.grid_size} (kp, kd) pairs keep every episode standing")
    print(f"best: kp {tuned.kp:.4f} m g l, kd {tuned.kd:.4f} m g l s, ki {tuned.ki:.4f} m g l/s: "
          f"cost {tuned.cost.mean_cost:.4g} ({tuned.cost.mean_cost / present.mean_cost:.3f}x the present reference)")
    print(json.dumps({"train": {"reference_kp": round(tuned.kp, 4), "reference_kd": round(tuned.kd, 4),
                                "reference_ki": round(tuned.ki, 4)}}))
    return 0
