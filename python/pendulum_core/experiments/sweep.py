"""python -m pendulum_core sweep SWEEP.json [--workers N] [--address ADDR] [--train PATH] [--retries N]

Trains one run per point of a sweep (a base config plus dotted-key overrides, from a grid, a list
or a seeded random sample), evaluates each run with the sway report's measures, and writes a
summary table (CSV) and a figure of the measures against the swept parameters. Ray runs the
points: on this machine's cores by default, or on a cluster (--address). Resumable: a point is
done when its result.json exists and parses; anything else is trained again.

The sweep file (paths relative to the current directory, like build/train's run_dir):

    {"base": "configs/thesis.json",            the config every point starts from
     "out": "runs/sweeps/thesis",              default runs/sweeps/<file name>
     "grid": {"env.filter_factor": [0.1, 0.5], "agent.actor_lr": [3e-5, 3e-4]},
        or "list": [{"env.filter_factor": 0.1}, {"env.filter_factor": 0.5, "agent.actor_lr": 3e-4}],
        or "random": {"n": 50, "seed": 0, "params": {"agent.actor_lr": {"low": 3e-5, "high": 3e-4, "log": true},
                                                     "agent.algorithm": {"choices": ["ddpg", "td3"]}}},
     "set": {"train.total_steps": 20000},      fixed overrides for every point (optional; a list's
                                               point may give one of these keys its own value)
     "seeds": [0, 1, 2],                       each point once per train.seed (optional)
     "eval": {"seeds": 5, "seconds": 60, "age_group": "Young", "vision": "Open", "surface": "Firm"},
     "keep_checkpoints": false}                a done point's checkpoint.pt (35 MB with a full buffer) is deleted

Layout of OUT: points/<id>/ (a run directory of build/train, plus result.json once trained and
evaluated), summary.csv, summary.png, points.json (every point with its overrides) and .locks/."""

from __future__ import annotations

import argparse
import csv
import fcntl
import io
import json
import math
import os
import pathlib
import re
import signal
import socket
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from .. import _core
from . import protocol, trainer
from .sweep_spec import EVAL_DEFAULTS, Point, Sweep, SweepError, eval_protocol, label, load_sweep
from .trainer import TrainerError, TrainerFailed, TrainerKilled, write_atomically


# ---------------------------------------------------------------------------------------------
# Training the points


def resolve_point(train: pathlib.Path, sweep: Sweep, point: Point) -> dict:
    """The point's full config as build/train resolves it: a bad key or value fails here, before
    any training, with the trainer's own one-line message."""
    try:
        config = trainer.resolve(sweep.base, sweep.overrides(point), train=train)
    except TrainerError as e:
        raise SweepError(f"{sweep.path}: point {point.index} ({point.id}): {e}") from None
    config.pop("output", None)  # the run directory and progress display are not the experiment
    return config


def resolve_points(train: pathlib.Path, sweep: Sweep) -> list[dict]:
    """resolve_point for every point, a few at a time."""
    with ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1)) as pool:
        return list(pool.map(lambda p: resolve_point(train, sweep, p), sweep.points))


def _nan_to_none(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    return x


# What build/train and the sweep write into a point's directory, finished or half-written.
POINT_FILES = re.compile(r"(config\.json|log\.jsonl|timing\.jsonl|actor_(best|last)\.txt|checkpoint\.pt|"
                         r"summary\.json|result\.json)(\.tmp)?")


def _clear_leftover(run_path: pathlib.Path) -> None:
    """Remove a point directory that a killed attempt left neither empty nor a run directory (the
    trainer was stopped while replacing it, before its config.json was in place), so that the next
    attempt is not refused. Only directories holding nothing but the trainer's own files go."""
    if not run_path.is_dir() or (run_path / "config.json").is_file():
        return
    entries = list(run_path.iterdir())
    if all(e.is_file() and POINT_FILES.fullmatch(e.name) for e in entries):
        for e in entries:
            e.unlink()
        run_path.rmdir()


def run_point(train: str, base: str, overrides: dict, run_dir: str, lock: str, evaluation: dict, *,
              keep_checkpoint: bool = True) -> dict:
    """Train one point into RUN_DIR and evaluate it (the body of the Ray task). A directory left by
    an earlier, unfinished attempt is replaced (--overwrite). An exclusive lock on LOCK, inherited by
    the trainer, keeps two attempts at one point from ever writing its directory at once (say the
    worker of the first died and its trainer lives on). Raises TrainerKilled when the trainer dies
    of a signal, TrainerFailed when it exits with an error; a run that diverged (exit 3) is a result.
    Without keep_checkpoint, a finished run's checkpoint.pt is deleted once it is evaluated."""
    t0 = time.perf_counter()
    run_path = pathlib.Path(run_dir)
    run_path.parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(lock).parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        _clear_leftover(run_path)
        try:
            result = trainer.train(base, run_path, overrides=overrides, train=train, overwrite=run_path.exists(),
                                   pass_fds=(fd,))
        except TrainerError as e:
            raise TrainerFailed(f"the trainer of {run_path.name} refused its config: {e}") from None
    finally:
        os.close(fd)  # the trainer has exited: the lock is free
    summary_file = run_path / "summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.is_file() else {}
    ok = result.status == "ok"
    measures = evaluate_run(run_path, **evaluation) if ok else {}
    if ok and not keep_checkpoint:
        (run_path / "checkpoint.pt").unlink(missing_ok=True)
    return {"status": result.status, "measures": measures, "train_wall_s": summary.get("wall_s"),
            "wall_s": time.perf_counter() - t0, "host": socket.gethostname(),
            "message": "" if ok else result.message}


# ---------------------------------------------------------------------------------------------
# Evaluation


def evaluate_run(run_dir, *, actor: str | None = None, **evaluation) -> dict[str, float]:
    """A trained run measured by the evaluation protocol (a sweep's "eval" section over the
    protocol's defaults): its policy and its classical reference controller closed-loop, survival
    and cost, and the report's sway measures against the group, with how many of them lie in the
    group's 5th-95th percentile range. Returns a flat dict of numbers (nan where no run stood);
    every key becomes a column of the sweep's table."""
    from .runs import load_run

    spec = eval_protocol({**EVAL_DEFAULTS, **evaluation})
    run = load_run(run_dir, actor)
    ev = protocol.evaluate(run.params, run.actor, spec, reference=run.reference_controller)
    out = {"survival": float(np.mean(ev.survived)), "mean_cost": ev.mean_cost,
           "classical_cost": ev.reference_cost, "cost_vs_classical": ev.cost_vs_reference,
           "cop_f50_full_band_hz": ev.cop_f50_full_band_hz}
    if run.params.w_tau > 0:  # the floor of a memoryless linear controller on the same objective and
        # runs (none without a torque cost: linear gains grow without saturation)
        from ..model.linear import runs_floor

        try:
            out["best_linear_cost"] = runs_floor(run.params, spec.seconds)
            out["cost_vs_best_linear"] = ev.mean_cost / out["best_linear_cost"]
        except (ValueError, np.linalg.LinAlgError):  # a model the linear floor cannot handle: no ratio
            pass
    from ..model.linear import upright_radii  # the policy's loop at upright, per axis

    for axis, radius in enumerate(upright_radii(run.params, run.actor)):
        out[_core.axis_name("upright_radius", axis)] = radius
    table = spec.reference()
    values = ev.sway.values if ev.sway else {}
    rows = protocol.compare_to_people(ev, table)
    for c in rows:
        if c.name in values:
            out[c.name] = c.model
    out["com_rms_mm"] = protocol.com_rms_mm(ev.standing, t_skip_s=spec.t_skip_s)
    # Within the people's 5th-95th percentiles: how many of the measures the group has a range for.
    out["n_within"] = sum(1 for c in rows if c.within)
    out["n_measures"] = sum(1 for c in rows if c.counted)
    return out


def measure_labels(evaluation: dict | None = None) -> tuple[dict, dict]:
    """Axis labels of evaluate_run's measures, and the reference group's (p5, p95) for those it has."""
    from ..analysis.reference import MEASURES

    labels = {"survival": "survival (fraction of runs)", "mean_cost": "mean cost per step",
              "classical_cost": "classical reference's cost", "cost_vs_classical": "cost / classical reference",
              "best_linear_cost": "best static linear policy's cost over the runs (linearised)",
              "cost_vs_best_linear": "cost / best static linear policy",
              "cop_f50_full_band_hz": "raw COP F50, 0-50 Hz (Hz)", "com_rms_mm": "COM RMS (mm)",
              "n_within": "measures within people's range",
              "upright_radius": "AP loop at upright: spectral radius (linearised)",
              "upright_radius_ml": "ML loop at upright: spectral radius (linearised)"}
    labels.update({k: f"{label} ({unit})" for k, (label, unit, _, _) in MEASURES.items()})
    table = eval_protocol({**EVAL_DEFAULTS, **(evaluation or {})}).reference()
    healthy = {k: (r.p5, r.p95) for k, r in table.ranges.items() if r.n_subjects >= 2}
    return labels, healthy


# ---------------------------------------------------------------------------------------------
# Results and the summary


def load_result(point_dir: pathlib.Path, point: Point) -> dict | None:
    """The point's result.json if it parses and is this point's; None otherwise (not done)."""
    try:
        result = json.loads((point_dir / "result.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(result, dict) or result.get("id") != point.id or not isinstance(result.get("measures"), dict):
        return None
    return result


def done_point_dirs(sweep_out) -> list[pathlib.Path]:
    """The run directories of a sweep's finished points (those with a result.json), sorted; [] if
    the sweep has not run."""
    return sorted(p for p in (pathlib.Path(sweep_out) / "points").glob("*") if (p / "result.json").is_file())


def config_difference(old: dict, new: dict, prefix: str = "") -> str | None:
    """The first key whose value differs between two resolved configs (keys only one has are
    ignored: a trainer with a new field keeps its old runs), as 'key: old then, new now'."""
    for key in old:
        if key not in new:
            continue
        a, b = old[key], new[key]
        if isinstance(a, dict) and isinstance(b, dict):
            d = config_difference(a, b, f"{prefix}{key}.")
            if d:
                return d
        elif a != b:
            return f"{prefix}{key}: {json.dumps(a)} then, {json.dumps(b)} now"
    return None


@dataclass(frozen=True)
class SweepSummary:
    """The done points of a sweep, as columns: ids (k,), each swept key's values (k,), status (k,),
    each measure (k,) as float (nan where missing); labels and the people's (p5, p95) for plots."""

    ids: np.ndarray
    params: dict[str, np.ndarray]
    status: np.ndarray
    wall_s: np.ndarray
    measures: dict[str, np.ndarray]
    labels: dict[str, str] = field(default_factory=dict)
    healthy: dict[str, tuple[float, float]] = field(default_factory=dict)


def _column(values) -> np.ndarray:
    """A swept key's values: integers, floats, or (strings, booleans, lists) their labels."""
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=np.int64)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.asarray(values, dtype=float)
    return np.asarray([label(v) for v in values], dtype=object)


def _cell(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return str(int(v)) if v.is_integer() and abs(v) < 1e15 else format(v, ".10g")
    return str(v)


def summarize(sweep: Sweep, results: dict[str, dict]) -> SweepSummary:
    """Every done point (results: id -> result.json), in the sweep's order."""
    done = [p for p in sweep.points if p.id in results]
    names = list(dict.fromkeys(k for p in done for k in results[p.id]["measures"]))

    def measure(p, k):
        v = results[p.id]["measures"].get(k)
        return float("nan") if v is None else float(v)

    labels, healthy = measure_labels(sweep.evaluation)
    return SweepSummary(
        ids=np.asarray([p.id for p in done], dtype=object),
        params={k: _column([p.overrides.get(k) for p in done]) for k in sweep.swept},
        status=np.asarray([results[p.id]["status"] for p in done], dtype=object),
        wall_s=np.asarray([results[p.id].get("wall_s") or float("nan") for p in done], dtype=float),
        measures={k: np.asarray([measure(p, k) for p in done], dtype=float) for k in names},
        labels={**labels, **{k: k for k in sweep.swept}}, healthy=healthy)


def summary_csv(summary: SweepSummary) -> str:
    """One row per done point: id, the swept keys, status, wall time (s), every measure."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["id", *summary.params, "status", "wall_s", *summary.measures])
    for i, pid in enumerate(summary.ids):
        w.writerow([pid, *(_cell(col[i]) for col in summary.params.values()), summary.status[i],
                    f"{summary.wall_s[i]:.1f}", *(_cell(col[i]) for col in summary.measures.values())])
    return buf.getvalue()


def write_summary(sweep: Sweep, results: dict[str, dict], *, figure: bool) -> None:
    summary = summarize(sweep, results)
    write_atomically(sweep.out / "summary.csv", summary_csv(summary))
    if figure and len(summary.ids):
        from ..analysis import plots

        buf = io.BytesIO()
        plots.sweep_measures(summary).savefig(buf, format="png", dpi=100)
        write_atomically(sweep.out / "summary.png", buf.getvalue())


# ---------------------------------------------------------------------------------------------
# The command


def log(msg: str) -> None:
    print(f"[sweep] {msg}", file=sys.stderr, flush=True)


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.0f} min"


def _lock_sweep(out: pathlib.Path) -> int:
    """An exclusive lock on OUT for this process's life: two sweeps never write one folder."""
    locks = out / ".locks"
    locks.mkdir(parents=True, exist_ok=True)
    fd = os.open(locks / "sweep", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise SweepError(f"another sweep is running in {out} (it holds {locks / 'sweep'})") from None
    os.set_inheritable(fd, False)
    return fd


def main(argv: list[str] | None = None) -> int:
    intro, _, rest = __doc__.partition("\n\nThe sweep file")
    ap = argparse.ArgumentParser(prog="python -m pendulum_core sweep", description=intro.split("\n\n", 1)[1],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog="The sweep file" + rest)
    ap.add_argument("sweep", help="the sweep file (JSON)")
    ap.add_argument("--workers", type=int, help="points trained at once on this machine (default: every core)")
    ap.add_argument("--address", help="a Ray cluster to run on: 'auto' or ray://HOST:10001")
    ap.add_argument("--train", help="the trainer executable (default: build/train of the repository)")
    ap.add_argument("--retries", type=int, default=3, help="tries after a worker or trainer dies (default 3)")
    args = ap.parse_args(argv)
    lock_fd = None
    try:
        if args.address and args.workers is not None:
            raise SweepError("--workers sets a local Ray's size; a cluster's (--address) is its own")
        if args.retries < 0:
            raise SweepError(f"--retries must be >= 0, got {args.retries}")
        sweep = load_sweep(args.sweep)
        train = trainer.find_train(args.train)
        configs = resolve_points(train, sweep)
        sweep.out.mkdir(parents=True, exist_ok=True)
        lock_fd = _lock_sweep(sweep.out)
        results: dict[str, dict] = {}
        for point, config in zip(sweep.points, configs):
            result = load_result(sweep.point_dir(point), point)
            if result is None:
                continue
            diff = config_difference(result.get("config", {}), config)
            if diff:
                raise SweepError(f"{sweep.point_dir(point)} was trained with another config ({diff}): "
                                 "give the sweep another 'out', or remove that directory to train it again")
            results[point.id] = result
    except (SweepError, TrainerError) as e:
        print(f"error: {e}", file=sys.stderr)
        if lock_fd is not None:
            os.close(lock_fd)
        return 2
    write_atomically(sweep.out / "points.json", json.dumps(
        {"sweep": str(sweep.path), "base": str(sweep.base), "set": sweep.fixed, "eval": sweep.evaluation,
         "points": [{"id": p.id, "overrides": p.overrides} for p in sweep.points]}, indent=1) + "\n")
    todo = [(p, c) for p, c in zip(sweep.points, configs) if p.id not in results]
    total = len(sweep.points)
    if not todo:
        write_summary(sweep, results, figure=True)
        log(f"all {total} points of {sweep.path.name} are done: {sweep.out / 'summary.csv'}, summary.png")
        os.close(lock_fd)
        return 0

    from . import cluster

    def stop(signum, frame):  # SIGTERM as Ctrl-C: Ray is shut down, the workers and trainers with it
        raise KeyboardInterrupt

    ray = cluster.start(args.address, args.workers)
    previous = signal.signal(signal.SIGTERM, stop)  # after Ray's start, which installs a handler of its own
    log(f"{sweep.path.name}: {total} points, {len(results)} done, {len(todo)} to train into {sweep.out} "
        f"({cluster.describe(ray)})")
    task = ray.remote(num_cpus=1, max_retries=args.retries, retry_exceptions=[TrainerKilled])(run_point)
    locks = sweep.out / ".locks"
    pending = {}
    for p, config in todo:
        ref = task.remote(str(train), str(sweep.base), sweep.overrides(p), str(sweep.point_dir(p)), str(locks / p.id),
                          sweep.evaluation, keep_checkpoint=sweep.keep_checkpoints)
        pending[ref] = (p, config)
    start, finished, failed = time.perf_counter(), 0, []
    try:
        while pending:
            [ref], _ = ray.wait(list(pending), num_returns=1)
            point, config = pending.pop(ref)
            try:
                outcome = ray.get(ref)
            except ray.exceptions.RayError as e:
                message = str(e.cause if isinstance(e, ray.exceptions.RayTaskError) and e.cause else e)
                failed.append(point.id)
                log(f"point {point.index} ({point.id}) failed: {message.strip().splitlines()[-1]}")
                continue
            result = {"id": point.id, "overrides": point.overrides, "set": sweep.fixed, **outcome,
                      "config": config, "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
            sweep.point_dir(point).mkdir(parents=True, exist_ok=True)  # a cluster without a shared OUT
            write_atomically(sweep.point_dir(point) / "result.json",
                             json.dumps(_nan_to_none(result), indent=1, allow_nan=False) + "\n")
            results[point.id] = result
            finished += 1
            write_summary(sweep, results, figure=False)
            left = len(pending) * (time.perf_counter() - start) / finished
            note = "" if outcome["status"] == "ok" else f", {outcome['status']}"
            log(f"{len(results)}/{total} done ({point.id}, {outcome['wall_s']:.1f} s{note})"
                + (f", ~{_duration(left)} left" if pending else ""))
    except KeyboardInterrupt:
        log(f"interrupted: {len(results)}/{total} points done; run the same command to go on")
        return 130
    finally:
        write_summary(sweep, results, figure=True)
        ray.shutdown()
        os.close(lock_fd)
        signal.signal(signal.SIGTERM, previous)
    elapsed = time.perf_counter() - start
    if failed:
        log(f"{len(results)}/{total} done, {len(failed)} failed ({', '.join(failed)}); "
            "run the same command to try them again")
        return 1
    log(f"all {total} points done ({finished} trained in {_duration(elapsed)}): {sweep.out / 'summary.csv'}, "
        "summary.png")
    return 0


def run(sweep_file, *, workers: int | None = None, train=None) -> pathlib.Path:
    """Train whatever points of SWEEP_FILE are not done yet (as the command does) and return the
    sweep's output folder; raises SweepError if any point could not be trained."""
    argv = [str(sweep_file)] + (["--workers", str(workers)] if workers else []) + (["--train", str(train)] if train else [])
    status = main(argv)
    if status != 0:
        raise SweepError(f"the sweep {sweep_file} did not finish (exit status {status}); see the messages above")
    return load_sweep(sweep_file).out


if __name__ == "__main__":
    sys.exit(main())
