"""The one launcher of build/train: find the executable, resolve a config the way the trainer
does (--dump-config), train a run, and write files atomically. Sweeps, fits, studies, benchmarks
and the golden recording all train through here."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..paths import BUILD

DIVERGED = 3  # build/train's exit status for a non-finite loss or action
CONFIG_ERROR = 2  # ... for a bad config or command line, before anything is written


class TrainerError(ValueError):
    """The trainer refused a config or command line; the message is its one line."""


class TrainerKilled(RuntimeError):
    """The trainer died of a signal (or was interrupted): worth retrying."""


class TrainerFailed(RuntimeError):
    """The trainer exited with an error: retrying would fail the same way."""


def find_train(path=None) -> pathlib.Path:
    """build/train: PATH if given, else the repository's build/train, else ./build/train."""
    candidates = [pathlib.Path(path)] if path is not None else [BUILD / "train", pathlib.Path("build/train")]
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return c.resolve()
    raise TrainerError(f"the trainer is not at {candidates[0]}: build it (tools/setup.sh) or pass --train PATH")


def config_args(config, overrides: dict | None = None) -> list[str]:
    """build/train's arguments for a config file and dotted-key overrides (--set KEY=JSON)."""
    args = ["--config", str(config)]
    for key, value in (overrides or {}).items():
        args += ["--set", f"{key}={json.dumps(value)}"]
    return args


def _last_line(stderr: str, returncode: int) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit status {returncode}"


def resolve(config, overrides: dict | None = None, *, train=None) -> dict:
    """The config as build/train resolves it (preset and recipe applied, defaults filled in). A
    bad key or value raises TrainerError with the trainer's own one-line message."""
    exe = find_train(train)
    r = subprocess.run([str(exe), *config_args(config, overrides), "--dump-config"], capture_output=True, text=True)
    if r.returncode != 0:
        raise TrainerError(_last_line(r.stderr, r.returncode).removeprefix("error: "))
    return json.loads(r.stdout)


@dataclass(frozen=True)
class TrainResult:
    run_dir: pathlib.Path
    status: str  # "ok", or "diverged" (a non-finite loss or action: a result, not an error)
    message: str  # the trainer's last line on stderr
    wall_s: float  # the launch's wall clock, s


def write_config(config: dict, path: pathlib.Path) -> pathlib.Path:
    """A config dict as a file the trainer can read."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, json.dumps(config, indent=2) + "\n")
    return path


def cost_floor(resolved: dict) -> float | None:
    """The cost per step an evaluation of a resolved config is measured against: the linearised
    model's best static linear policy over runs of train.eval_seconds from the reset
    (model.linear.best_static_policy). None when the config gives its own train.cost_floor, or has
    no torque cost (w_tau 0: without saturation the linear floor is unbounded)."""
    env, t = resolved.get("env", {}), resolved.get("train", {})
    if t.get("cost_floor", 0) > 0 or not env.get("w_tau", 0) > 0:
        return None
    return _optimum(resolved).cost


def initial_gain(resolved: dict) -> list[float] | None:
    """train.init_gain for a resolved config whose train.init_policy is best_static and that gives
    none: that policy's gain, row-major [actions, observation entries]; None otherwise. Raises
    ValueError where the linear floor does not exist (no torque cost)."""
    t = resolved.get("train", {})
    if t.get("init_policy", "random") != "best_static" or t.get("init_gain"):
        return None
    if not resolved.get("env", {}).get("w_tau", 0) > 0:
        raise ValueError("train.init_policy best_static needs a torque cost (env.w_tau > 0): without one the "
                         "linear model's best gains grow without bound")
    return [float(k) for k in np.atleast_2d(_optimum(resolved).K).ravel()]


def _optimum(resolved: dict):
    from ..model.linear import runs_optimum
    from ..model.params import params_from_dict

    return runs_optimum(params_from_dict(resolved["env"]), resolved.get("train", {}).get("eval_seconds", 60.0))


def launch_overrides(resolved: dict, *, floor: bool = True, no_floor=None) -> dict:
    """What the launch adds to a resolved config: train.cost_floor (cost_floor; with `floor`), and
    train.init_gain where train.init_policy asks for it (initial_gain). A floor that cannot be
    computed is left out, as the model still trains (`no_floor`, if given, is called with the
    reason); a start that cannot be computed raises ValueError, as the run would not be the one
    asked for."""
    out = {}
    gain = initial_gain(resolved)
    if gain is not None:
        out["train.init_gain"] = gain
    try:
        value = cost_floor(resolved) if floor else None
    except ValueError as e:  # numpy's LinAlgError among them
        value = None
        if no_floor is not None:
            no_floor(e)
    if value is not None:
        out["train.cost_floor"] = value
    return out


def train(config, run_dir, *, overrides: dict | None = None, train=None, overwrite: bool = False,
          progress: bool = False, pass_fds: tuple[int, ...] = (), extra_args: tuple[str, ...] = (),
          floor: bool = True) -> TrainResult:
    """Train CONFIG (a file, or a dict written beside RUN_DIR as RUN_DIR.json) into RUN_DIR. With
    `floor`, the evaluations are also given against cost_floor (train.cost_floor), computed here.
    Raises TrainerKilled when the trainer dies of a signal, TrainerError when it refuses the
    config, TrainerFailed on any other error; a run that diverged (exit 3) is a result."""
    exe = find_train(train)
    run_path = pathlib.Path(run_dir)
    if isinstance(config, dict):
        config = write_config(config, run_path.with_name(run_path.name + ".json"))
    try:
        resolved = resolve(config, overrides, train=train)
    except (TrainerError, TrainerFailed):
        resolved = None  # the launch itself says what is wrong
    if resolved is not None:
        try:
            added = launch_overrides(resolved, floor=floor)
        except ValueError as e:
            raise TrainerError(str(e)) from None
        overrides = {**(overrides or {}), **added}
    cmd = [str(exe), *config_args(config, overrides), "--run-dir", str(run_path), *extra_args]
    if not progress:
        cmd += ["--set", "output.progress=false"]
    if overwrite:
        cmd.append("--overwrite")
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, pass_fds=pass_fds)
    wall = time.perf_counter() - t0
    last = _last_line(r.stderr, r.returncode)
    if r.returncode < 0 or r.returncode in (130, 137, 143):
        raise TrainerKilled(f"the trainer of {run_path.name} was stopped ({last})")
    if r.returncode == DIVERGED:
        return TrainResult(run_path, "diverged", last, wall)
    if r.returncode == CONFIG_ERROR:
        raise TrainerError(last.removeprefix("error: "))
    if r.returncode != 0:
        raise TrainerFailed(f"the trainer of {run_path.name} failed with exit status {r.returncode}: {last}")
    return TrainResult(run_path, "ok", last, wall)


def main(argv: list[str]) -> int:
    """python -m pendulum_core train ARGS: build/train ARGS with its output live (the user's own
    training, whose progress line they watch); its exit status."""
    try:
        exe = find_train(None)
    except TrainerError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    argv = list(argv)
    own_floor = any(a.startswith("train.cost_floor=") for a in argv)  # the user's, 0 (none) included
    if not any(a in argv for a in ("--dump-config", "--help", "-h", "--resume")):
        r = subprocess.run([str(exe), *argv, "--dump-config"], capture_output=True, text=True)
        if r.returncode == 0:  # otherwise the run itself says what is wrong
            t0 = time.perf_counter()
            try:
                added = launch_overrides(json.loads(r.stdout), floor=not own_floor,
                                         no_floor=lambda e: print(f"cost floor: none ({e})", file=sys.stderr))
            except ValueError as e:  # the start asked for cannot be computed
                print(f"error: {e}", file=sys.stderr)
                return 2
            except KeyboardInterrupt:
                return 130
            if "train.cost_floor" in added:
                print(f"cost floor: {added['train.cost_floor']:.4g} per step, the linearised model's best static "
                      f"linear policy (computed in {time.perf_counter() - t0:.0f} s)", file=sys.stderr)
            if "train.init_gain" in added:
                print("initial policy: the best static linear policy, gain " +
                      " ".join(f"{k:.4g}" for k in added["train.init_gain"]), file=sys.stderr)
            argv += [a for key, value in added.items() for a in ("--set", f"{key}={json.dumps(value)}")]
    try:
        return subprocess.run([str(exe), *argv]).returncode
    except KeyboardInterrupt:  # the trainer has the same SIGINT, checkpoints and exits 130
        return 130


def write_atomically(path, data: str | bytes) -> None:
    """Write to PATH.tmp, flush it to disk, then rename over PATH: a reader sees the old file or the
    whole new one, never a part (the trainer's atomic_file does the same)."""
    path = pathlib.Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
