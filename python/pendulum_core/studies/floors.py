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
- where actor-critic learning with an exact critic of the recipe's discounted return (agent.gamma)
  over the runs' states stops, from the best static linear policy (model.linear.exact_critic_policy):
  what the discount alone costs.
- each run directory given: the policy it delivers, or --actor best|last.
- with --near-floor N: N random linear policies at 1.1x and 1.25x the floor (or
  --near-floor-ratios), simulated, and the range of each sway measure among them: how much the
  objective itself decides the sway.

Usage: python -m pendulum_core study floors [--config configs/default.json] [--runs DIR ...] [--near-floor N]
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


def floors(config: dict, spec: protocol.Protocol, run_dirs=(), actor: str | None = None, log=print) -> dict:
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
    gains = {"best static linear policy": best.K, "best PD": pd, "classical reference": None if pid else K_classical}
    for name, policy, stationary, analytic in candidates:
        log(f"simulating the {name}")
        rows[name] = {**measure(p, policy, spec), "analytic": analytic,
                      **({} if stationary is None else {"stationary": stationary})}
        if gains.get(name) is not None:
            rows[name]["upright_radius"] = linear.axis_spectral_radii(p, gains[name])
    gamma = float(config.get("agent", {}).get("gamma", 0.98))
    log(f"following an exact critic's policy gradient at gamma {gamma:g} from the floor")
    exact = linear.exact_critic_policy(model, best.K, gamma, steps=steps, initial=initial)
    rows[f"an exact critic's stop at gamma {gamma:g}, from the best static linear policy"] = {
        **measure(p, linear.static_controller(exact.K), spec), "analytic": exact.cost,
        "stationary": linear.stationary_cost(model, exact.K), "upright_radius": linear.axis_spectral_radii(p, exact.K)}
    for d in run_dirs:
        run = load_run(d, actor)
        if run.params.axes != p.axes or run.params.observation_dim != p.observation_dim:
            raise ValueError(f"{d}: its model's observation is not the config's ({run.params.observation_dim} "
                             f"against {p.observation_dim} entries)")
        log(f"simulating {d}")
        rows[f"learned: {pathlib.Path(d).name}"] = {**measure(run.params, run.actor, spec),
                                                    "upright_radius": linear.upright_radii(run.params, run.actor)}
    for row in rows.values():
        if "cost" in row:
            row["cost_vs_best_static"] = row["cost"] / best.cost
    for row in rows.values():
        row["stationary_vs_best_static"] = row["stationary"] / quiet.cost if "stationary" in row else None
    return {"floor": best.cost, "stationary_floor": quiet.cost, "floor_policy": np.atleast_2d(best.K).tolist(),
            "steps": steps, "rows": rows}


def policy_at_ratio(model, K, d, ratio: float, steps: int, initial: np.ndarray) -> np.ndarray:
    """K + s d with s > 0 such that its linearised cost over the runs is `ratio` times K's
    (episode_cost; bisection to 1e-9 of s): K the floor, d a direction."""
    target = ratio * linear.episode_cost(model, K, steps, initial)

    def below(s):
        return linear.episode_cost(model, K + s * d, steps, initial) < target  # inf (unstable) is not below

    lo, hi = 0.0, 1.0
    while below(hi):
        lo, hi = hi, 2.0 * hi
        if hi > 1e6:
            raise ValueError("policy_at_ratio: the cost does not reach the ratio along this direction")
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if below(mid) else (lo, mid)
    return K + lo * d


def relative_curvature(model, K, steps: int, initial: np.ndarray, h: float = 1e-2) -> np.ndarray:
    """The Hessian of the linearised cost over the runs at K, with each gain in units of itself and
    the cost in units of K's: H_ij = d2 J / du_i du_j / J at K_i = u_i |K_i| (central differences of
    h). Shape (size, size). Its eigenvalues say how much each direction of the gains costs: a move
    of u along an eigenvector of eigenvalue c costs about c u^2 / 2 of the floor."""
    K = np.asarray(K, dtype=float)
    scale = np.where(np.abs(K) > 0, np.abs(K), 1.0).ravel()
    J0 = linear.episode_cost(model, K, steps, initial)

    def cost(*moves):
        u = np.zeros(K.size)
        for i, s in moves:
            u[i] += s * h
        return linear.episode_cost(model, K + (u * scale).reshape(K.shape), steps, initial)

    n = K.size
    H = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            H[i, j] = H[j, i] = (cost((i, 1), (j, 1)) - cost((i, 1), (j, -1)) - cost((i, -1), (j, 1))
                                 + cost((i, -1), (j, -1))) / (4 * h * h * J0)
    return H


def near_floor(config: dict, spec: protocol.Protocol, ratios=(1.1, 1.25), directions: int = 40, seed: int = 0,
               log=print, floor_policy=None) -> dict:
    """How far the sway can move among controllers that all come near the floor: for each ratio,
    `directions` linear policies K* + s d, K* the best static policy of the runs and d a random
    perturbation of each gain in units of itself (d_i ~ N(0, K*_i^2), seeded by `seed`), s such
    that the linearised cost over the runs is that ratio of the floor; each simulated under the
    protocol. Returns ratio -> {"simulated_ratio": [lo, hi], measure: [lo, hi]}, the floor's own
    measures under "floor", and under "curvature" the eigenvalues of relative_curvature at the floor.
    floor_policy: K* where already solved (floors' "floor_policy"), else solved here."""
    p = params_from_dict(config.get("env", {}))
    steps = int(round(spec.seconds / p.dt))
    model, initial = linear.linearise(p), linear.reset_covariance(p)
    K = np.atleast_2d(linear.best_static_policy(p, steps=steps).K if floor_policy is None else floor_policy)
    floor = measure(p, linear.static_controller(K), spec)
    rng = np.random.default_rng(seed)
    curvature = np.linalg.eigvalsh(relative_curvature(model, K, steps, initial))
    out = {"floor": {m: floor[m] for m in MEASURES}, "directions": directions, "seed": seed,
           "curvature": [float(c) for c in curvature], "ratios": {}}
    for ratio in ratios:
        rows = []
        for _ in range(directions):
            policy = policy_at_ratio(model, K, rng.normal(size=K.shape) * np.abs(K), ratio, steps, initial)
            rows.append(measure(p, linear.static_controller(policy), spec))
        log(f"{directions} policies at {ratio:g}x the floor simulated")
        span = {m: [float(np.nanmin([r[m] for r in rows])), float(np.nanmax([r[m] for r in rows]))] for m in MEASURES}
        costs = [r["cost"] / floor["cost"] for r in rows]
        out["ratios"][f"{ratio:g}"] = {"simulated_ratio": [min(costs), max(costs)],
                                       "stood": sum(r["stood"] == r["runs"] for r in rows), **span}
    return out


def near_floor_markdown(result: dict, spec: protocol.Protocol) -> list[str]:
    lines = ["## How much the objective decides the sway", "",
             f"{result['directions']} linear policies at each ratio of the floor (the best static policy with "
             "each gain perturbed at random, in units of itself, and scaled so that its linearised cost over the "
             f"runs is that ratio; seed {result['seed']}), each over the same {spec.runs} runs. A measure's spread is "
             "max/min over the policies.", "",
             "| linearised cost / floor | simulated cost / floor | stood in every run | " +
             " | ".join(f"{LABELS[m]}: range (spread)" for m in MEASURES) + " |",
             "|---|---|---|" + "---|" * len(MEASURES),
             "| 1 (the floor) | 1 | | " + " | ".join(fmt(result["floor"][m]) for m in MEASURES) + " |"]
    for ratio, row in result["ratios"].items():
        lo, hi = row["simulated_ratio"]
        lines.append(f"| {ratio} | {lo:.2f}-{hi:.2f} | {row['stood']}/{result['directions']} | " +
                     " | ".join(f"{fmt(row[m][0])}-{fmt(row[m][1])} ({row[m][1] / row[m][0]:.2f})" for m in MEASURES)
                     + " |")
    c = result["curvature"]
    return lines + ["", "The linearised cost's curvature at the floor, each gain in units of itself (eigenvalues of "
                    "its Hessian over the floor's cost; a move of u along an eigenvector of eigenvalue c costs about "
                    "c u^2 / 2 of the floor): " + ", ".join(f"{x:.2g}" for x in c) +
                    f". {sum(x < 1e-3 for x in c)} of {len(c)} directions are flatter than 1e-3, where a tenth "
                    "above the floor allows moves of more than 14 times the gains themselves.", ""]


def markdown(name: str, result: dict, spec: protocol.Protocol) -> list[str]:
    lines = [f"## {name}", "",
             f"{spec.runs} runs of {spec.seconds:g} s from the reset (seeds {spec.seeds[0]}-{spec.seeds[-1]}); the "
             f"best static linear policy's cost over such runs, on the linearised model: {result['floor']:.3g} per "
             "step.", "",
             "| controller | cost per step over the runs (simulated) | / best static linear | stationary cost "
             "(linear model) | / best static linear | stood | " + " | ".join(LABELS[m] for m in MEASURES) +
             " | loop at upright, per axis |",
             "|---|---|---|---|---|---|" + "---|" * len(MEASURES) + "---|"]
    for label, row in result["rows"].items():
        stationary = (f"{row['stationary']:.3g} | {row['stationary_vs_best_static']:.2f}" if "stationary" in row
                      else " | ")
        if "cost" not in row:
            lines.append(f"| {label} | | | {stationary} | |" + " |" * len(MEASURES) + " |")
            continue
        radius = " / ".join(f"{r:.4f}" for r in row.get("upright_radius", ()))
        lines.append(f"| {label} | {row['cost']:.3g} | {row['cost_vs_best_static']:.2f} | {stationary} | "
                     f"{row['stood']}/{row['runs']} | " + " | ".join(fmt(row[m]) for m in MEASURES) + f" | {radius} |")
    return lines + ["", "The first ratio is over the best static linear policy for these runs "
                    f"({result['floor']:.3g}); the second over the best one for quiet standing "
                    f"({result['stationary_floor']:.3g}, stationary). Learned policies' stationary costs are not "
                    "computed (they are not linear). The loop at upright: per axis (AP / ML), the spectral radius "
                    "of the linearised closed loop under the policy's gain at upright (a learned actor's by "
                    "central differences); above 1 that axis's loop grows from upright, and the policy holds "
                    "only by its nonlinearity, in a limit cycle or a drift, or falls.", ""]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study floors", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "default.json"), help="trainer config")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=JSON", help="config override, as train's")
    ap.add_argument("--runs", nargs="*", default=[], help="run directories whose actors to measure")
    ap.add_argument("--actor", choices=("best", "last"), default=None,
                    help="which saved policy (default: the one each run delivers, its train.deliver)")
    ap.add_argument("--seeds", type=int, default=protocol.DEFAULT.runs, help="runs per controller")
    ap.add_argument("--seconds", type=float, default=protocol.DEFAULT.seconds, help="length of a run, s")
    ap.add_argument("--out", default=None, help="output folder (default runs/studies/floors/NAME)")
    ap.add_argument("--near-floor", type=int, default=0, metavar="N",
                    help="add N random linear policies at 1.1x and 1.25x the floor, simulated: how far the sway "
                         "can move among controllers that all come near the optimum (0: off)")
    ap.add_argument("--near-floor-ratios", default="1.1,1.25", metavar="R,R,...",
                    help="--near-floor: the ratios of the floor to place the policies at (default 1.1,1.25)")
    args = ap.parse_args(argv)

    def log(msg):
        print(f"[floors] {msg}", file=sys.stderr, flush=True)

    try:
        config = load_config(args.config, args.set)
        spec = protocol.Protocol(runs=args.seeds, seconds=args.seconds)
        try:
            ratios = tuple(float(r) for r in args.near_floor_ratios.split(","))
        except ValueError:
            ratios = ()
        if not ratios or not all(r > 1 for r in ratios):
            raise ValueError(f"--near-floor-ratios: numbers above 1, separated by commas, got {args.near_floor_ratios!r}")
        result = floors(config, spec, args.runs, args.actor, log)
        if args.near_floor:
            result["near_floor"] = near_floor(config, spec, ratios, directions=args.near_floor, log=log,
                                              floor_policy=np.array(result["floor_policy"]))
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    name = pathlib.Path(args.config).stem
    out = pathlib.Path(args.out) if args.out else RUNS / "studies" / "floors" / name
    out.mkdir(parents=True, exist_ok=True)
    (out / "floors.json").write_text(json.dumps(result, indent=2) + "\n")
    command = "python -m pendulum_core study floors " + " ".join(argv)
    text = "\n".join([f"# Floors: {name}", "", f"`{command.strip()}`", "", *markdown(name, result, spec),
                      *(near_floor_markdown(result["near_floor"], spec) if "near_floor" in result else [])])
    (out / "report.md").write_text(text)
    print(text)
    log(f"wrote {out / 'report.md'}")
    return 0
