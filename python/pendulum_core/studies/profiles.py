"""What the data identify in a fitted preset: each free parameter's profile of the distance, and
the interval of its values that the data cannot tell from the best (experiments/profiles.py).

The preset is profiled against the targets it was fitted to, on its own body, with the classical
controller's free parameters (fit.CLASSICAL_FREE, or those of --free; --parameters picks some),
with the fit's objective: eyes open and closed of the same subjects are a joint fit with their
Romberg quotients, a two-axis preset is profiled against the recordings' ML COP too, and a
population target (--target population:Old) adds the population table's measures. A one-axis
preset fitted through the two-axis model takes that model's ML axis from --ml-axis-from. --hold NAME=VALUE
keeps a parameter at a value for the whole study (it is then not refitted): the delay profiled
with the muscle at a physiological contraction time is
    study profiles --parameters sensory_delay --hold muscle_time_constant=0.113 --grid sensory_delay=0.05:0.25

Usage: python -m pendulum_core study profiles [--preset young_adult] [--target group:Young:Open]
           [--parameters NAME ...] [--points 7] [--max-evals 150] [--out runs/studies/profiles]
Writes OUT/profiles.csv, OUT/intervals.json, OUT/profiles.md, OUT/profiles.png and OUT/best_config.json
(the best model found on the held-out seeds: the preset's own or a profile point's)."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import pathlib
import sys
import time

import numpy as np

from ..analysis import distance as dist
from ..experiments import cluster, fit
from ..experiments import profiles as prof
from ..experiments.configs import resolve
from ..experiments.trainer import write_atomically
from ..model.params import load_preset, params_from_dict, preset_path
from ..paths import DATA, RUNS


def log(msg: str) -> None:
    print(f"[profiles] {msg}", file=sys.stderr, flush=True)


def _pairs(specs: list[str], what: str) -> dict[str, str]:
    out = {}
    for s in specs:
        name, sep, value = s.partition("=")
        if not sep or not name or not value:
            raise ValueError(f"{what} {s!r}: expected NAME=VALUE")
        out[name] = value
    return out


def preset_problem(preset: str, targets: list[dist.Target], *, hold: dict[str, float], runs: int = 4,
                   seconds: float = 60.0, populations=(), free=None, data_dir=DATA,
                   romberg_weight: float = 1.0, ml_axis_from: str | None = None) -> tuple[fit.Problem, dict[str, float]]:
    """The classical fit's problem around a preset (on the target's body unless the preset has
    its own) and the preset's values of the free parameters, with the fit's objective: each
    recorded target in its condition (a two-axis preset's against its ML profile too), each
    population target's measures, and the Romberg quotients of eyes open and closed.
    `ml_axis_from`: a two-axis preset whose ML axis (its ml_ fields and ML gains) a one-axis
    preset fitted through the two-axis model is profiled with."""
    populations = list(populations)
    if not targets and not populations:
        raise ValueError("no target")
    base = resolve({"env": {"preset": preset}}, f"preset {preset}")
    if ml_axis_from:
        ml = resolve({"env": {"preset": ml_axis_from}}, f"--ml-axis-from {ml_axis_from}")
        if params_from_dict(ml["env"]).axes != 2:
            raise ValueError(f"--ml-axis-from {ml_axis_from}: not a two-axis preset")
        base["env"].update({k: v for k, v in ml["env"].items() if k.startswith("ml_")})
        base["train"].update({k: v for k, v in ml["train"].items() if k.endswith("_ml")})
    two_axis = params_from_dict(base["env"]).axes == 2
    if populations and not two_axis:
        raise ValueError(f"preset {preset}: a population target needs a two-axis preset")
    target = targets[0] if targets else fit.population_stand_in(populations[0])
    body_of = populations[0] if populations else target
    if body_of.height_m is not None and not {"mass", "length", "inertia"} <= set(load_preset(preset)):
        fit.apply_body(base, body_of)  # a preset fitted before bodies were the target's
    base["env"].update(fit.condition_env(target.vision, target.surface))
    conditions = fit.joint_conditions(target, list(targets), populations, two_axis=two_axis, data_dir=data_dir,
                                      romberg_weight=romberg_weight)
    free = tuple(p for p in (free or fit.CLASSICAL_FREE) if p.name not in hold)
    problem = fit.Problem("classical", base, free, target.profile, seeds=tuple(range(1, runs + 1)), seconds=seconds,
                          also=conditions.also, quotients=conditions.quotients, quotient_weight=romberg_weight,
                          population=conditions.population, ml_target=conditions.ml_target)
    problem = dataclasses.replace(problem, base_config=problem.config(hold))  # model fields and gains alike
    return problem, fit.base_values(problem)


def bootstrap_conditions(problem: fit.Problem, targets: list[dist.Target]) -> list[tuple]:
    """(name, recorded target, population target) per condition of `problem`, as
    experiments.profiles.bootstrap_targets takes them; `targets` are its recorded targets in order."""
    recorded = iter(targets)
    first = next(recorded, None)
    out = [("", first, problem.population)]
    for c in problem.also:
        out.append((c.name, next(recorded) if c.target is not None else None, c.population))
    return out


def _units() -> dict[str, str]:
    from .. import _core
    units = {name: doc.rsplit(", ", 1)[-1] for name, doc in _core.param_fields()}
    return {**units, "kp": "m g h", "kd": "m g h s", "ki": "m g h/s"}


def markdown(preset: str, targets: list[dist.Target], populations, at_preset: float, best_distance: float, intervals,
             profiles_, supports, hold: dict[str, float], resamples: int, command: str) -> str:
    what = "subjects" if not targets or len(targets[0].subjects) > 1 else "trials"
    against = [f"{t.name} ({len(t.subjects)} subjects, {len(t.trials)} trials)" for t in targets] + \
        [f"{p.name} ({len(p.subjects)} subjects)" for p in populations]
    lines = [f"Preset `{preset}` against {' and '.join(against)}. Command: `{command}`.", "",
             f"The preset's held-out distance: {at_preset:.3g}; the best model found: {best_distance:.3g}. A value's "
             f"support is the fraction of {resamples} targets rebuilt from the {what} resampled with replacement that "
             f"its refitted model fits at least as well as the best model; the interval is where the support is at "
             f"least {prof.SUPPORT:.0%}."
             + (f" Held throughout: {', '.join(f'{k} = {v:g}' for k, v in hold.items())}." if hold else ""), "",
             "| parameter | search range | profile minimum at | values the data cannot tell from the best | "
             "held-out distance, lowest and highest value | support, lowest and highest value |",
             "|---|---|---|---|---|---|"]
    for p, iv, sup in zip(profiles_, intervals, supports):
        lines.append(f"| `{p.parameter}` | {p.low:g}–{p.high:g}{' (log)' if p.log else ''} | {iv.best:.3g} | "
                     f"{iv.text()} | {p.distance[0]:.3g}, {p.distance[-1]:.3g} | {sup[0]:.2f}, {sup[-1]:.2f} |")
    return "\n".join(lines) + "\n"


def update_preset(preset: str, intervals) -> pathlib.Path:
    """Puts each interval (rounded to 4 significant digits) into the preset file's "intervals",
    keeping the others; the file is replaced atomically. Returns its path."""
    path = preset_path(preset)
    data = json.loads(path.read_text())
    record = data.setdefault("intervals", {})
    for iv in intervals:
        record[iv.parameter] = {"low": float(f"{iv.low:.4g}"), "high": float(f"{iv.high:.4g}"),
                                "identified": iv.identified}
    write_atomically(path, json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study profiles", description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="young_adult", help="the fitted preset to profile")
    ap.add_argument("--target", action="append", default=None,
                    help="the targets it was fitted to, as fit's --target (default group:Young:Open): recorded ones "
                         "(eyes open and closed: a joint fit, with the Romberg quotients) and population:AGE[:VISION]")
    ap.add_argument("--romberg-weight", type=float, default=1.0,
                    help="as fit's: the weight of each Romberg quotient's term in a joint fit of eyes open and closed")
    ap.add_argument("--ml-axis-from", default=None, metavar="PRESET",
                    help="a one-axis preset fitted through the two-axis model: the two-axis preset whose ML axis "
                         "it was fitted with (e.g. young_adult_2d)")
    ap.add_argument("--free", action="append", default=None, metavar="NAME=LOW:HIGH[:log]",
                    help="the fit's free parameters (repeatable; default: the classical controller's list)")
    ap.add_argument("--parameters", nargs="*", default=None, help="free parameters to profile (default: all)")
    ap.add_argument("--hold", action="append", default=[], metavar="NAME=VALUE",
                    help="hold a model field or gain at VALUE throughout (not refitted, not profiled)")
    ap.add_argument("--grid", action="append", default=[], metavar="NAME=LOW:HIGH",
                    help="profile NAME over [LOW, HIGH] instead of its whole search range")
    ap.add_argument("--points", type=int, default=7, help="grid values per parameter")
    ap.add_argument("--max-evals", type=int, default=200, help="candidates per refit")
    ap.add_argument("--resamples", type=int, default=200, help="bootstrap resamples of the target")
    ap.add_argument("--runs", type=int, default=6, help="model runs per candidate (seeds 1..N)")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--out", default=None, help="default runs/studies/profiles/PRESET")
    ap.add_argument("--update-preset", action="store_true",
                    help="write the intervals into the preset's file (configs/presets/PRESET.json, key 'intervals')")
    ap.add_argument("--no-ray", action="store_true", help="evaluate in this process")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--address", default=None)
    args = ap.parse_args(argv)
    try:
        if args.points < 2:
            raise ValueError(f"--points must be >= 2, got {args.points}")
        hold = {}
        for name, value in _pairs(args.hold, "--hold").items():
            try:
                hold[name] = float(value)
            except ValueError:
                raise ValueError(f"--hold {name}={value}: VALUE must be a number") from None
        grids = {}
        for name, rng in _pairs(args.grid, "--grid").items():
            lo, _, hi = rng.partition(":")
            try:
                grids[name] = (float(lo), float(hi))
            except ValueError:
                raise ValueError(f"--grid {name}={rng}: expected NAME=LOW:HIGH with numbers") from None
        specs = args.target or ["group:Young:Open"]
        from ..analysis.population import parse_population_target
        targets = [dist.parse_target(t, args.data) for t in specs if not t.startswith("population:")]
        populations = [parse_population_target(t, args.data) for t in specs if t.startswith("population:")]
        if len({p.vision for p in populations}) < len(populations):
            raise ValueError(f"--target {specs}: the same population condition twice")
        free = tuple(fit.parse_free(f) for f in args.free) if args.free else None
        problem, best = preset_problem(args.preset, targets, hold=hold, runs=args.runs, seconds=args.seconds,
                                       populations=populations, free=free, data_dir=args.data,
                                       romberg_weight=args.romberg_weight, ml_axis_from=args.ml_axis_from)
        names = [p.name for p in problem.free]
        chosen = args.parameters or names
        for name in [*chosen, *grids]:
            if name not in names:
                raise ValueError(f"{name!r}: not a free parameter here ({', '.join(names)})")
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out or RUNS / "studies" / "profiles" / args.preset)
    out.mkdir(parents=True, exist_ok=True)
    ray = None if args.no_ray else cluster.start(args.address, args.workers)
    t0 = time.perf_counter()
    resampled = prof.bootstrap_targets(bootstrap_conditions(problem, targets), args.data,
                                       resamples=args.resamples, ml=problem.ml_target is not None,
                                       quotients=tuple(problem.quotients))
    preset_model = prof.held_out_model(problem, problem.base_config)
    at_preset = fit.FALL_PENALTY if preset_model is None else prof.distance_of(problem, preset_model)
    against = " and ".join(t.name for t in [*targets, *populations])
    log(f"{args.preset} against {against}: held-out distance {at_preset:.4f}")
    profiles_ = []
    for name in chosen:
        spec = problem.free[names.index(name)]
        grid = prof.grid_of(spec, args.points, *grids.get(name, (None, None)))
        profiles_.append(prof.profile(problem, best, name, grid, max_evals=args.max_evals, ray=ray, progress=lambda n, i, k, v, d: log(
            f"{n}: {i}/{k} at {v:.4g}: held-out distance {d:.4f} ({time.perf_counter() - t0:.0f} s)")))
    # The preset is a point of every profile: at its own values it is as good as it is,
    # whatever the refits from a neighbouring grid value find.
    if preset_model is not None:
        at_preset_fit = problem.evaluate(np.array([p.to_unit(best[p.name]) for p in problem.free])).distance
        profiles_ = [prof.with_point(p, best[p.parameter], at_preset, at_preset_fit, preset_model, problem.base_config)
                     for p in profiles_]
    # Each value is compared with the best model found: the preset's own, or a profile point's
    # (held-out distances, so the search's own seeds do not pick it).
    candidates = [(at_preset, preset_model, problem.base_config)] + [
        (d, m, c) for p in profiles_ for d, m, c in zip(p.distance, p.models, p.configs)]
    best_distance, best_model, best_config = min((c for c in candidates if c[1] is not None), key=lambda c: c[0],
                                                 default=(at_preset, None, None))
    if best_model is None:
        print("error: every model fell on the held-out seeds", file=sys.stderr)
        return 1
    write_atomically(out / "best_config.json", json.dumps(best_config, indent=2) + "\n")  # a preset candidate
    supports = [prof.support(p, best_model, resampled, problem.weights, problem.population_weight,
                             problem.quotient_weight) for p in profiles_]
    intervals = [prof.interval(p, s) for p, s in zip(profiles_, supports)]
    command = " ".join(["python -m pendulum_core study profiles", *(argv if argv is not None else sys.argv[1:])])
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["parameter", "value", "held_out_distance", "fit_distance", "support", "point"])
    for p, sup in zip(profiles_, supports):
        for v, d, f, s, c in zip(p.grid, p.distance, p.fit_distance, sup, p.configs):
            w.writerow([p.parameter, f"{v:.6g}", f"{d:.6g}", f"{f:.6g}", f"{s:.4g}",
                        "preset" if c is problem.base_config else "refit"])
    write_atomically(out / "profiles.csv", buf.getvalue())
    write_atomically(out / "intervals.json", json.dumps(
        {"preset": args.preset, "target": against, "best_held_out_distance": best_distance,
         "preset_held_out_distance": at_preset, "hold": hold, "resamples": args.resamples, "support": prof.SUPPORT,
         "command": command,
         "intervals": {iv.parameter: {"best": iv.best, "low": iv.low, "high": iv.high, "open_low": iv.open_low,
                                      "open_high": iv.open_high, "identified": iv.identified, "coarse": iv.coarse}
                       for iv in intervals}},
        indent=2) + "\n")
    write_atomically(out / "profiles.md", markdown(args.preset, targets, populations, at_preset, best_distance, intervals, profiles_, supports,
                                                   hold, args.resamples, command))
    if args.update_preset:
        path = update_preset(args.preset, intervals)
        log(f"wrote the intervals of {', '.join(iv.parameter for iv in intervals)} into {path}")
    from ..analysis.plots import distance_profiles
    distance_profiles(profiles_, intervals, supports, units=_units(),
                      title=f"{args.preset}: profiles of the distance").savefig(out / "profiles.png", dpi=110)
    log(f"done in {time.perf_counter() - t0:.0f} s: {out}/profiles.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
