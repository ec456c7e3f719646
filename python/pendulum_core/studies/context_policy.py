"""A context policy against dedicated controllers: at each point (values of the policy's context
fields), train one controller on that model alone with the policy's own recipe, then evaluate both
by the protocol (as the sway report does) and compare their cost per step and the required sway
measures. The bar: cost within 1.2x, each measure within 10%.

Usage: python -m pendulum_core study context-policy RUN_DIR --point stiffness=145,damping=0.77 [--point ...]
           [--steps 30000] [--seeds 5] [--seed S] [--out runs/studies/context-policy] [--reuse]
A point leaves the fields it does not name at the run's own values; no --point: the run's values."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from .._core import load_mlp
from ..experiments import protocol, trainer
from ..experiments.runs import policy_file
from ..model.context import load_context_policy
from ..model.params import params_to_dict
from ..paths import RUNS

MEASURES = protocol.REQUIRED_MEASURES


def parse_point(text: str, names: list[str]) -> dict[str, float]:
    out = {}
    for item in filter(None, text.split(",")):
        name, sep, value = item.partition("=")
        if not sep or name not in names:
            raise SystemExit(f"--point {text!r}: expected NAME=VALUE with NAME one of {', '.join(names)}")
        out[name] = float(value)
    return out


def measure(params, policy, seeds: int, seconds: float) -> dict:
    ev = protocol.evaluate(params, policy, protocol.Protocol(runs=seeds, seconds=seconds))
    values = ev.sway.values if ev.sway else {}
    return {"survival": float(np.mean(ev.survived)), "mean_cost": ev.mean_cost,
            **{m: values.get(m, float("nan")) for m in MEASURES}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study context-policy", description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--point", action="append", default=[])
    ap.add_argument("--steps", type=int, default=30000, help="training steps of a dedicated controller")
    ap.add_argument("--seeds", type=int, default=5, help="evaluation runs per policy")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--out", default=str(RUNS / "studies" / "context-policy"))
    ap.add_argument("--train", help="build/train (default: the repository's)")
    ap.add_argument("--seed", type=int, default=None, help="train.seed of the dedicated controllers (default the run's)")
    ap.add_argument("--reuse", action="store_true",
                    help="keep a dedicated controller already trained in --out from the same config")
    args = ap.parse_args(argv)
    run = load_context_policy(args.run_dir)
    base = run.base_params()
    points = [parse_point(p, run.field_names) for p in args.point] or [{}]
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for i, point in enumerate(points):
        values = [point.get(n, v) for n, v in zip(run.field_names, run.context.values(base))]
        params = run.context.apply(base, values)
        cfg = json.loads(json.dumps(run.config))
        cfg.pop("context")
        cfg["env"] = params_to_dict(params)
        cfg["train"].update(total_steps=args.steps, eval_every=min(cfg["train"]["eval_every"], 2500),
                            checkpoint_every=0)
        if args.seed is not None:
            cfg["train"]["seed"] = args.seed
        run_dir = out / f"point{i}"
        cfg["output"] = {"run_dir": str(run_dir), "progress": False}
        cfg_path = out / f"point{i}.json"
        same = (args.reuse and cfg_path.is_file() and json.loads(cfg_path.read_text()) == cfg
                and (run_dir / "summary.json").is_file())
        train_s = json.loads((run_dir / "summary.json").read_text())["wall_s"] if same else None
        if not same:
            try:
                result = trainer.train(cfg, run_dir, train=args.train, overwrite=True)
            except (trainer.TrainerError, trainer.TrainerFailed) as e:
                print(f"error: point {i}: {e}", file=sys.stderr)
                return 1
            if result.status != "ok":
                print(f"error: point {i}: the dedicated controller diverged ({result.message})", file=sys.stderr)
                return 1
            train_s = result.wall_s
        dedicated = measure(params, load_mlp(str(policy_file(run_dir))), args.seeds, args.seconds)
        context = measure(params, run.at(params), args.seeds, args.seconds)
        row = {"point": dict(zip(run.field_names, values)), "dedicated": dedicated, "context": context,
               "dedicated_train_s": round(train_s, 1),
               "cost_ratio": context["mean_cost"] / dedicated["mean_cost"],
               **{f"{m}_rel_diff": context[m] / dedicated[m] - 1 for m in MEASURES}}
        row["passes"] = bool(row["cost_ratio"] <= 1.2 and all(abs(row[f"{m}_rel_diff"]) <= 0.1 for m in MEASURES)
                             and context["survival"] == 1.0)
        rows.append(row)
        print(json.dumps(row), flush=True)
    (out / "check.json").write_text(json.dumps(rows, indent=2) + "\n")
    print("| point | cost ctx/ded | " + " | ".join(f"{m} ctx / ded (diff)" for m in MEASURES) + " | passes |")
    print("|---" * (len(MEASURES) + 3) + "|")
    for r in rows:
        cells = [f"{r['context'][m]:.3g} / {r['dedicated'][m]:.3g} ({100 * r[f'{m}_rel_diff']:+.0f}%)" for m in MEASURES]
        label = ", ".join(f"{k} {v:.3g}" for k, v in r["point"].items())
        print(f"| {label} | {r['cost_ratio']:.2f} | " + " | ".join(cells) + f" | {'yes' if r['passes'] else 'no'} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
