"""How far each controller is from the optimum of its own objective.

For a trainer config, the optimal-control floors of its linearised model (model.linear) beside
the config's classical reference and, with --runs, learned policies: each controller runs the
evaluation protocol (the sweeps' runs: --seeds runs of --seconds from the reset, seeds from 2000),
and its simulated mean cost per step is given over the best static linear policy's cost over the
same runs (the floor that sweeps, reports and the trainer's log use), with its sway measures.

- LQR on the true state: the cost of full knowledge, not a controller of the observation
  (analytic only).
- LQG: a Kalman filter over the linearised state with the LQR gain, started from the reset's law;
  the floor of any causal controller of the observation in quiet standing.
- the best static linear policy of the observation, and the best PD on it.
- the config's classical reference (train.reference_kp, ...), the PD fitted with the preset.
- each run directory given: its actor (--actor best|last).

Usage: python -m pendulum_core study floors [--config configs/default.json] [--runs DIR ...]
Writes OUT/report.md and OUT/floors.json (OUT: runs/studies/floors/NAME, NAME the config's stem)."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

from ..analysis.markdown import fmt
from ..experiments import protocol
from ..experiments.configs import load_config
from ..experiments.runs import load_run, reference_controller
from ..model import linear
from ..model.params import params_from_dict
from ..paths import ROOT, RUNS

MEASURES = ("ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz", "ap_f95_hz")
LABELS = {"ap_rms_mm": "AP RMS (mm)", "ap_mean_velocity_mm_s": "mean velocity (mm/s)", "ap_f50_hz": "F50 (Hz)",
          "ap_f95_hz": "F95 (Hz)"}


def measure(p, policy, spec: protocol.Protocol) -> dict:
    """One controller under the protocol: mean cost per step, runs that stood, sway measures."""
    runs = protocol.simulate_runs(p, policy, spec)
    up = [t for t in runs if not t.terminated]
    sway = protocol.model_sway(up, t_skip_s=spec.t_skip_s, lowpass_hz=spec.lowpass_hz) if up else None
    return {"cost": float(np.mean(np.concatenate([-t.reward for t in runs]))), "stood": len(up), "runs": len(runs),
            **{m: (sway.values.get(m, float("nan")) if sway else float("nan")) for m in MEASURES}}


def floors(config: dict, spec: protocol.Protocol, run_dirs=(), actor: str = "best", log=print) -> dict:
    """The table's rows for a resolved config: name -> measured values and analytic costs."""
    p = params_from_dict(config.get("env", {}))
    if not p.w_tau > 0:
        raise ValueError("the config has no torque cost (env.w_tau 0): its linear floor is unbounded, since the "
                         "saturation that would bound the gains is left out of the linearised model")
    steps = int(round(spec.seconds / p.dt))
    model = linear.linearise(p)
    initial = linear.reset_covariance(p)
    t0 = time.perf_counter()
    best = linear.best_static_policy(p, steps=steps)
    quiet = linear.best_static_policy(p)  # the stationary optimum, for quiet standing
    pd = linear.best_pd_policy(p, steps=steps).K
    control = linear.lqg_controller(p)
    log(f"floors solved in {time.perf_counter() - t0:.0f} s")
    classical = reference_controller(config, p)
    K_classical = linear.pd_policy(model, p, [g[0] for g in classical.gains], [g[1] for g in classical.gains])
    pid = any(g[2] for g in classical.gains)  # an integral is not a static policy: no analytic cost
    rows = {"LQR on the true state (not realisable)": {"stationary": control.lqr_cost}}
    candidates = [("LQG", control.controller, control.cost, None),
                  ("best static linear policy", linear.static_controller(best.K), linear.stationary_cost(model, best.K),
                   best.cost),
                  ("best PD", linear.static_controller(pd), linear.stationary_cost(model, pd),
                   linear.episode_cost(model, pd, steps, initial)),
                  ("classical reference", classical, None if pid else linear.stationary_cost(model, K_classical),
                   None if pid else linear.episode_cost(model, K_classical, steps, initial))]
    for name, policy, stationary, analytic in candidates:
        log(f"simulating the {name}")
        rows[name] = {**measure(p, policy, spec), "analytic": analytic,
                      **({} if stationary is None else {"stationary": stationary})}
    for d in run_dirs:
        run = load_run(d, actor)
        if run.params.axes != p.axes or run.params.observation_dim != p.observation_dim:
            raise ValueError(f"{d}: its model's observation is not the config's ({run.params.observation_dim} "
                             f"against {p.observation_dim} entries)")
        log(f"simulating {d}")
        rows[f"learned: {pathlib.Path(d).name}"] = measure(run.params, run.actor, spec)
    for row in rows.values():
        if "cost" in row:
            row["cost_vs_best_static"] = row["cost"] / best.cost
    for row in rows.values():
        row["stationary_vs_best_static"] = row["stationary"] / quiet.cost if "stationary" in row else None
    return {"floor": best.cost, "stationary_floor": quiet.cost, "steps": steps, "rows": rows}


def markdown(name: str, result: dict, spec: protocol.Protocol) -> list[str]:
    lines = [f"## {name}", "",
             f"{spec.runs} runs of {spec.seconds:g} s from the reset (seeds {spec.seeds[0]}-{spec.seeds[-1]}); the "
             f"best static linear policy's cost over such runs, on the linearised model: {result['floor']:.3g} per "
             "step.", "",
             "| controller | cost per step over the runs (simulated) | / best static linear | stationary cost "
             "(linear model) | / best static linear | stood | " + " | ".join(LABELS[m] for m in MEASURES) + " |",
             "|---|---|---|---|---|---|" + "---|" * len(MEASURES)]
    for label, row in result["rows"].items():
        stationary = (f"{row['stationary']:.3g} | {row['stationary_vs_best_static']:.2f}" if "stationary" in row
                      else " | ")
        if "cost" not in row:
            lines.append(f"| {label} | | | {stationary} | |" + " |" * len(MEASURES))
            continue
        lines.append(f"| {label} | {row['cost']:.3g} | {row['cost_vs_best_static']:.2f} | {stationary} | "
                     f"{row['stood']}/{row['runs']} | " + " | ".join(fmt(row[m]) for m in MEASURES) + " |")
    return lines + ["", "The first ratio is over the best static linear policy for these runs "
                    f"({result['floor']:.3g}); the second over the best one for quiet standing "
                    f"({result['stationary_floor']:.3g}, stationary). Learned policies' stationary costs are not "
                    "computed (they are not linear).", ""]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study floors", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.json"), help="trainer config")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=JSON", help="config override, as train's")
    ap.add_argument("--runs", nargs="*", default=[], help="run directories whose actors to measure")
    ap.add_argument("--actor", choices=("best", "last"), default="best")
    ap.add_argument("--seeds", type=int, default=protocol.DEFAULT.runs, help="runs per controller")
    ap.add_argument("--seconds", type=float, default=protocol.DEFAULT.seconds, help="length of a run, s")
    ap.add_argument("--out", default=None, help="output folder (default runs/studies/floors/NAME)")
    args = ap.parse_args(argv)

    def log(msg):
        print(f"[floors] {msg}", file=sys.stderr, flush=True)

    try:
        config = load_config(args.config, args.set)
        spec = protocol.Protocol(runs=args.seeds, seconds=args.seconds)
        result = floors(config, spec, args.runs, args.actor, log)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    name = pathlib.Path(args.config).stem
    out = pathlib.Path(args.out) if args.out else RUNS / "studies" / "floors" / name
    out.mkdir(parents=True, exist_ok=True)
    (out / "floors.json").write_text(json.dumps(result, indent=2) + "\n")
    command = "python -m pendulum_core study floors " + " ".join(argv)
    text = "\n".join([f"# Floors: {name}", "", f"`{command.strip()}`", "", *markdown(name, result, spec)])
    (out / "report.md").write_text(text)
    print(text)
    log(f"wrote {out / 'report.md'}")
    return 0
