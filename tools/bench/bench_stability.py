#!/usr/bin/env python3
"""Train a config for several seeds and summarise stability: the cost of every evaluation
against the run's classical reference (train.reference_kp/kd/ki), the final and best policies,
the largest excursion, the time to the first policy within 3x the reference, chatter (median
frequency of the controller torque) and the final policies' sway against people.
Writes summary.json and stability.png (cost of every evaluation against steps) to --out/CONFIG.

Usage: python tools/bench_stability.py configs/thesis.json [--seeds 0 1 2 3 4] [--jobs 2]
       [--eval-every 1000] [--out runs/stability]"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import pendulum_core as pc
from pendulum_core.analysis.reference import builtin_reference
from pendulum_core.analysis.sway import spectral_measures, welch_psd
from pendulum_core.experiments import protocol, trainer
from pendulum_core.experiments.runs import load_run
from pendulum_core.paths import RUNS


def f50(x, fs):
    return spectral_measures(welch_psd(x, fs), f_max_hz=fs / 2).f50_hz


def chatter(params, actor, seeds=range(100, 103)):
    """Median frequency (Hz) of tau_nc and of raw COP over 60 s runs, after the protocol's transient."""
    tau, cop = [], []
    for s in seeds:
        tr = pc.simulate(params, policy=actor, duration=60, seed=s)
        if not tr.terminated:
            k0 = int(round(protocol.T_SKIP_S * tr.fs))
            tau.append(f50(tr.tau_nc[k0:], tr.fs))
            cop.append(f50(tr.cop[k0:], tr.fs))
    return (float(np.median(tau)), float(np.median(cop))) if tau else (float("nan"),) * 2


SWAY = protocol.REQUIRED_MEASURES


def sway_of(params, policy):
    """The protocol's required AP COP measures of a policy."""
    standing = [t for t in protocol.simulate_runs(params, policy) if not t.terminated]
    return {k: protocol.model_sway(standing).values[k] for k in SWAY} if standing else dict.fromkeys(SWAY, float("nan"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--eval-every", type=int, default=1000)
    ap.add_argument("--out", default=str(RUNS / "stability"))
    ap.add_argument("--train", help="build/train (default: the repository's)")
    ap.add_argument("--no-train", action="store_true", help="only summarise runs already in --out")
    args = ap.parse_args()
    base = json.loads(pathlib.Path(args.config).read_text())
    out = pathlib.Path(args.out) / pathlib.Path(args.config).stem
    out.mkdir(parents=True, exist_ok=True)

    def train(seed):
        cfg = json.loads(json.dumps(base))
        cfg.setdefault("train", {}).update(seed=seed, eval_every=args.eval_every)
        cfg.setdefault("output", {}).update(progress=False)
        trainer.train(cfg, out / f"seed{seed}", train=args.train, overwrite=True)
        return seed

    if not args.no_train:
        with ThreadPoolExecutor(args.jobs) as pool:
            for seed in pool.map(train, args.seeds):
                print(f"seed {seed} trained", file=sys.stderr)

    first_run = load_run(out / f"seed{args.seeds[0]}")
    pd = first_run.reference_controller
    pd_tau, pd_cop = chatter(first_run.params, pd)
    pd_sway = sway_of(first_run.params, pd)
    people = builtin_reference()
    print(f"config {args.config}; evaluation every {args.eval_every} steps (5 episodes of 60 s)")
    print(f"reference (classical, kp {pd.kp:.4g} N m/rad, kd {pd.kd:.4g} N m s/rad, ki {pd.ki:.4g}): "
          f"tau_nc F50 {pd_tau:.2f} Hz, raw COP F50 {pd_cop:.1f} Hz")
    print(f"{'seed':>4s} {'final':>7s} {'best':>6s} {'worst after 1st<3x':>19s} {'evals>3x':>8s} "
          f"{'t survive':>9s} {'t <3x':>7s} {'survive':>7s} {'tau F50':>8s} {'COP F50':>8s}   cost/PD per evaluation")
    summary = []
    for seed in args.seeds:
        run = load_run(out / f"seed{seed}")
        ratios = np.array([e["cost_vs_pd"] for e in run.evals])
        survival = np.array([e["survival"] for e in run.evals])
        timing = [json.loads(line) for line in (run.path / "timing.jsonl").read_text().splitlines()]
        wall = {t["step"]: t["wall_s"] for t in timing}
        good = np.flatnonzero(ratios < 3)
        first = int(good[0]) if good.size else None
        t_first = wall.get(run.evals[first]["step"]) if first is not None else float("nan")
        alive = np.flatnonzero(survival == 1.0)
        t_alive = wall.get(run.evals[int(alive[0])]["step"]) if alive.size else float("nan")
        worst = float(ratios[first:].max()) if first is not None else float("nan")
        tau_f50, cop_f50 = chatter(run.params, run.actor)
        sway_final = sway_of(run.params, run.actor)
        row = dict(seed=seed, final=float(ratios[-1]), best=float(ratios.min()), worst_after_first=worst,
                   evals_above_3x=int((ratios[first:] >= 3).sum()) if first is not None else len(ratios),
                   seconds_to_within_3x=t_first, seconds_to_survive_all=t_alive, final_survival=float(survival[-1]), tau_f50_hz=tau_f50,
                   cop_f50_hz=cop_f50, sway_final=sway_final, curve=ratios.round(3).tolist(),
                   steps=[e["step"] for e in run.evals])
        summary.append(row)
        print(f"{seed:4d} {row['final']:7.2f} {row['best']:6.2f} {worst:19.1f} {row['evals_above_3x']:8d} "
              f"{t_alive:8.1f}s {t_first:6.1f}s {row['final_survival']:7.2f} {tau_f50:7.2f}  {cop_f50:7.1f}   "
              + " ".join(f"{r:.2g}" for r in ratios))
    print("AP COP of the final policies (10 Hz low-pass), against young adults, eyes open (p5-p95):")
    print(f"{'':>12s} " + " ".join(f"{k:>22s}" for k in SWAY))
    print(f"{'people':>12s} " + " ".join(f"{people.ranges[k].p5:10.3g}-{people.ranges[k].p95:<11.3g}" for k in SWAY))
    print(f"{'reference':>12s} " + " ".join(f"{pd_sway[k]:22.3g}" for k in SWAY))
    for row in summary:
        print(f"{'seed ' + str(row['seed']):>12s} " + " ".join(f"{row['sway_final'][k]:22.3g}" for k in SWAY))
    from pendulum_core.analysis.plots import stability_curves
    fig = stability_curves({f"seed {r['seed']}": (np.array(r["steps"]), np.array(r["curve"])) for r in summary},
                           title=f"{pathlib.Path(args.config).name}: cost of each evaluation")
    fig.savefig(out / "stability.png", dpi=120)
    print(f"wrote {out / 'summary.json'} and {out / 'stability.png'}")
    (out / "summary.json").write_text(json.dumps(dict(config=args.config, pd_tau_f50_hz=pd_tau, reference_sway=pd_sway,
                                                      pd_cop_f50_hz=pd_cop, runs=summary), indent=1))


if __name__ == "__main__":
    main()
