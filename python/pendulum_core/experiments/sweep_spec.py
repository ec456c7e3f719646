"""The sweep file: a base config plus dotted-key overrides, from a grid, a list or a seeded
random sample, each point once per training seed; checked and expanded into points with stable
ids. The grammar is documented in experiments/sweep.py, the driver."""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import pathlib
import re
from dataclasses import dataclass, field

import numpy as np

from . import protocol

SWEEP_KEYS = ("description", "base", "out", "grid", "list", "random", "set", "seeds", "eval", "keep_checkpoints")
EVAL_DEFAULTS = {"seeds": protocol.DEFAULT.runs, "seconds": protocol.DEFAULT.seconds,
                 "age_group": protocol.DEFAULT.age_group, "vision": protocol.DEFAULT.vision,
                 "surface": protocol.DEFAULT.surface}


class SweepError(ValueError):
    """A bad sweep file or point; the message is one line that names the key."""



@dataclass(frozen=True)
class Point:
    index: int  # position in the expanded sweep (for messages; the id does not depend on it)
    id: str  # stable name from the overrides: the point's directory under OUT/points
    overrides: dict  # dotted key -> JSON value, the point's own


@dataclass(frozen=True)
class Sweep:
    path: pathlib.Path
    base: pathlib.Path
    out: pathlib.Path
    fixed: dict  # "set": overrides every point shares
    points: list[Point]
    swept: list[str]  # the dotted keys the points set, in first-seen order
    evaluation: dict = field(default_factory=lambda: dict(EVAL_DEFAULTS))
    keep_checkpoints: bool = False  # else a done point's checkpoint.pt goes (a sweep never resumes one)

    def overrides(self, point: Point) -> dict:
        """A point's dotted-key overrides of the base config: the fixed ones, then its own."""
        return {**self.fixed, **point.overrides}

    def point_dir(self, point: Point) -> pathlib.Path:
        return self.out / "points" / point.id


def _unknown(where: str, key: str, known) -> SweepError:
    close = difflib.get_close_matches(key, list(known), n=1)
    hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(known)})"
    return SweepError(f"{where}: unknown key '{key}'{hint}")


def _check_dotted(where: str, key) -> str:
    if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z_]\w*\.[A-Za-z_]\w*", key):
        raise SweepError(f"{where}: '{key}' is not a dotted config key SECTION.KEY (e.g. env.filter_factor)")
    if key == "output.run_dir":
        raise SweepError(f"{where}: 'output.run_dir' is set by the sweep (each point trains into OUT/points/<id>)")
    return key


def _check_value(where: str, value):
    if isinstance(value, (dict, type(None))) or (isinstance(value, float) and not math.isfinite(value)):
        raise SweepError(f"{where}: must be a number, boolean, string or list, got {json.dumps(value)}")
    return value


def _number(where: str, value, *, integer: bool = False):
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok or not math.isfinite(value):
        raise SweepError(f"{where} must be {'an integer' if integer else 'a number'}, got {json.dumps(value)}")
    return value


def _round_sig(x: float, digits: int = 6) -> float:
    """x to `digits` significant digits: sampled values stay readable in ids, tables and --set."""
    return float(f"{x:.{digits}g}")


def _expand_grid(grid, where: str) -> list[dict]:
    if not isinstance(grid, dict) or not grid:
        raise SweepError(f"{where}: 'grid' must be an object of dotted keys and lists of values")
    for key, values in grid.items():
        _check_dotted(f"{where}: grid", key)
        if not isinstance(values, list) or not values:
            raise SweepError(f"{where}: 'grid.{key}' must be a non-empty list of values")
        for v in values:
            _check_value(f"{where}: a value of 'grid.{key}'", v)
    return [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]


def _expand_list(points, where: str) -> list[dict]:
    if not isinstance(points, list) or not points:
        raise SweepError(f"{where}: 'list' must be a non-empty list of objects of overrides")
    for i, p in enumerate(points):
        if not isinstance(p, dict):
            raise SweepError(f"{where}: 'list[{i}]' must be an object of dotted keys and values")
        for key, v in p.items():
            _check_dotted(f"{where}: list[{i}]", key)
            _check_value(f"{where}: 'list[{i}].{key}'", v)
    return [dict(p) for p in points]


def _expand_random(spec, where: str) -> list[dict]:
    """n points drawn from one numpy Generator seeded with spec["seed"], point by point and
    parameter by parameter, so that the first k points of a larger n are the same k points."""
    if not isinstance(spec, dict):
        raise SweepError(f"{where}: 'random' must be an object with n, seed and params")
    for key in spec:
        if key not in ("n", "seed", "params"):
            raise _unknown(f"{where}: random", key, ("n", "seed", "params"))
    for key in ("n", "seed", "params"):
        if key not in spec:
            raise SweepError(f"{where}: 'random.{key}' is missing")
    n = _number(f"{where}: 'random.n'", spec["n"], integer=True)
    seed = _number(f"{where}: 'random.seed'", spec["seed"], integer=True)
    if n < 1 or seed < 0:
        raise SweepError(f"{where}: 'random.n' must be >= 1 and 'random.seed' >= 0, got {n} and {seed}")
    params = spec["params"]
    if not isinstance(params, dict) or not params:
        raise SweepError(f"{where}: 'random.params' must be an object of dotted keys and distributions")
    draws = []
    for key, dist in params.items():
        _check_dotted(f"{where}: random.params", key)
        at = f"{where}: 'random.params.{key}'"
        if not isinstance(dist, dict):
            raise SweepError(f"{at} must be an object: {{\"low\", \"high\"[, \"log\", \"integer\"]}} "
                             "or {\"choices\"}")
        if "choices" in dist:
            for k in dist:
                if k != "choices":
                    raise _unknown(at, k, ("choices",))
            choices = dist["choices"]
            if not isinstance(choices, list) or not choices:
                raise SweepError(f"{at}.choices must be a non-empty list of values")
            for v in choices:
                _check_value(f"{at}.choices", v)
            draws.append((key, "choice", choices))
            continue
        for k in dist:
            if k not in ("low", "high", "log", "integer"):
                raise _unknown(at, k, ("low", "high", "log", "integer", "choices"))
        if "low" not in dist or "high" not in dist:
            raise SweepError(f"{at} needs 'low' and 'high' (or 'choices')")
        integer = dist.get("integer", False)
        log = dist.get("log", False)
        if not isinstance(integer, bool) or not isinstance(log, bool):
            raise SweepError(f"{at}: 'log' and 'integer' must be true or false")
        low = _number(f"{at}.low", dist["low"], integer=integer)
        high = _number(f"{at}.high", dist["high"], integer=integer)
        if not low < high:
            raise SweepError(f"{at}: 'low' must be below 'high', got {low} and {high}")
        if log and low <= 0:
            raise SweepError(f"{at}: a log-uniform range needs low > 0, got {low}")
        draws.append((key, ("int" if integer else "float") + ("-log" if log else ""), (low, high)))
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        point = {}
        for key, kind, arg in draws:
            if kind == "choice":
                point[key] = arg[int(rng.integers(len(arg)))]
                continue
            low, high = arg
            if kind.endswith("-log"):
                x = math.exp(rng.uniform(math.log(low), math.log(high + (1 if kind.startswith("int") else 0))))
            else:
                x = rng.uniform(low, high + (1 if kind.startswith("int") else 0))
            point[key] = min(int(math.floor(x)), high) if kind.startswith("int") else _round_sig(x)
        out.append(point)
    return out


def label(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "x".join(label(v) for v in value)
    return str(value)


def point_id(overrides: dict) -> str:
    """A point's directory name: a readable slug of its overrides and a hash of their exact values,
    independent of the order of keys and of points in the file."""
    canonical = json.dumps(overrides, sort_keys=True, separators=(",", ":"))
    digest = hashlib.sha1(canonical.encode()).hexdigest()[:8]
    slug = "_".join(f"{k.split('.', 1)[1]}={label(v)}" for k, v in sorted(overrides.items()))
    slug = re.sub(r"[^A-Za-z0-9.+=_-]", "", slug)[:80]
    return f"{slug}-{digest}" if slug else digest


def parse_sweep(spec, path) -> Sweep:
    """A sweep file's content checked and expanded; SweepError names the bad key."""
    path = pathlib.Path(path)
    where = str(path)
    if not isinstance(spec, dict):
        raise SweepError(f"{where}: must hold a JSON object")
    for key in spec:
        if key not in SWEEP_KEYS:
            raise _unknown(where, key, SWEEP_KEYS)
    if not isinstance(spec.get("base"), str):
        raise SweepError(f"{where}: 'base' (the config every point starts from) must be a path")
    base = pathlib.Path(spec["base"]).resolve()
    if not base.is_file():
        raise SweepError(f"{where}: 'base' = {spec['base']!r}: no such file")
    out = spec.get("out", f"runs/sweeps/{path.stem}")
    if not isinstance(out, str) or not out:
        raise SweepError(f"{where}: 'out' must be a folder path")
    kinds = [k for k in ("grid", "list", "random") if k in spec]
    if len(kinds) != 1:
        raise SweepError(f"{where}: needs exactly one of 'grid', 'list' or 'random', got "
                         f"{', '.join(repr(k) for k in kinds) or 'none'}")
    kind = kinds[0]
    points = {"grid": _expand_grid, "list": _expand_list, "random": _expand_random}[kind](spec[kind], where)
    fixed = spec.get("set", {})
    if not isinstance(fixed, dict):
        raise SweepError(f"{where}: 'set' must be an object of dotted keys and values")
    for key, v in fixed.items():
        _check_dotted(f"{where}: set", key)
        _check_value(f"{where}: 'set.{key}'", v)
    if "seeds" in spec:
        seeds = spec["seeds"]
        if not isinstance(seeds, list) or not seeds:
            raise SweepError(f"{where}: 'seeds' must be a non-empty list of integers (train.seed)")
        for s in seeds:
            if _number(f"{where}: a value of 'seeds'", s, integer=True) < 0:
                raise SweepError(f"{where}: 'seeds' must be >= 0, got {s}")
        if "train.seed" in fixed or any("train.seed" in p for p in points):
            raise SweepError(f"{where}: 'train.seed' is set by 'seeds' and by the points or 'set'; use one")
        points = [{**p, "train.seed": s} for p in points for s in seeds]
    swept = list(dict.fromkeys(k for p in points for k in p))
    for key in swept:  # a list's point may change a value of 'set'; a grid or sample would hide it
        if key in fixed and kind != "list":
            raise SweepError(f"{where}: '{key}' is both swept and in 'set'")
    evaluation = dict(EVAL_DEFAULTS)
    ev = spec.get("eval", {})
    if not isinstance(ev, dict):
        raise SweepError(f"{where}: 'eval' must be an object ({', '.join(EVAL_DEFAULTS)})")
    for key, v in ev.items():
        if key not in EVAL_DEFAULTS:
            raise _unknown(f"{where}: eval", key, EVAL_DEFAULTS)
        evaluation[key] = v
    if _number(f"{where}: 'eval.seeds'", evaluation["seeds"], integer=True) < 1:
        raise SweepError(f"{where}: 'eval.seeds' must be >= 1")
    _number(f"{where}: 'eval.seconds'", evaluation["seconds"])
    try:
        eval_protocol(evaluation).reference()
    except (ValueError, TypeError) as e:
        raise SweepError(f"{where}: 'eval': {e}") from None
    seen: dict[str, int] = {}
    result = []
    for i, overrides in enumerate(points):
        pid = point_id(overrides)
        if pid in seen:
            raise SweepError(f"{where}: points {seen[pid]} and {i} are the same ({json.dumps(overrides)})")
        seen[pid] = i
        result.append(Point(i, pid, overrides))
    keep = spec.get("keep_checkpoints", False)
    if not isinstance(keep, bool):
        raise SweepError(f"{where}: 'keep_checkpoints' must be true or false, got {json.dumps(keep)}")
    return Sweep(path, base, pathlib.Path(out).resolve(), dict(fixed), result, swept, evaluation, keep)


def load_sweep(path) -> Sweep:
    path = pathlib.Path(path)
    try:
        spec = json.loads(path.read_text())
    except OSError as e:
        raise SweepError(f"cannot read sweep file {path}: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise SweepError(f"{path}: not valid JSON ({e})") from None
    return parse_sweep(spec, path)


def eval_protocol(evaluation: dict) -> protocol.Protocol:
    """A sweep's "eval" section as the evaluation protocol it names."""
    return protocol.Protocol(runs=evaluation["seeds"], seconds=evaluation["seconds"], age_group=evaluation["age_group"],
                             vision=evaluation["vision"], surface=evaluation["surface"])
