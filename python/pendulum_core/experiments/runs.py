"""Trained runs from ./build/train: their config, actor, logs and classical reference.
Needs no torch: the actor file is read by the C++ core (include/pendulum/learning/mlp_file.hpp)."""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass, field

from .. import _core
from ..model.params import params_from_dict
from ..model.simulation import PD_REFERENCE_GAINS, ClassicalController


@dataclass(frozen=True)
class Run:
    """A run directory, loaded."""

    path: pathlib.Path
    config: dict
    params: _core.Params
    actor: _core.Mlp
    episodes: list[dict] = field(repr=False)
    evals: list[dict] = field(repr=False)
    reference: dict | None = None  # the classical reference's evaluation the trainer logged
    actor_file: pathlib.Path | None = None  # the policy file `actor` was read from

    @property
    def reference_controller(self) -> ClassicalController:
        """The classical controller the trainer compared against (train.reference_kp, _kd, _ki in
        units of m g l; the PD reference of the thesis model where the config has none)."""
        return reference_controller(self.config, self.params)


def reference_controller(config: dict, params: _core.Params) -> ClassicalController:
    """The classical reference of a trainer config: on each axis of the model, gains
    train.reference_kp (m g l/rad), reference_kd (m g l s/rad) and reference_ki (m g l/(rad s)),
    spelled per axis (reference_kp_ml, ...); the trainer's defaults (the PD reference) where the
    config has none."""
    train = config.get("train", {})
    defaults = dict(zip(("kp", "kd", "ki"), (*PD_REFERENCE_GAINS, 0.0)))
    return ClassicalController.per_axis(params, [
        [train.get("reference_" + _core.axis_name(gain, axis), d) for gain, d in defaults.items()]
        for axis in range(params.axes)])


def delivered_actor(config: dict) -> str:
    """Which policy a run delivers, 'best' or 'last': its config's train.deliver (the trainer's
    default, 'last', where the config predates the key)."""
    return config.get("train", {}).get("deliver", "last")


def policy_file(run_dir, actor: str | None = None) -> pathlib.Path:
    """RUN_DIR's actor_<actor>.txt ('last' or 'best'); with actor None, the policy the run
    delivers (delivered_actor of its config.json)."""
    path = pathlib.Path(run_dir)
    if actor is None:
        cfg_file = path / "config.json"
        if not cfg_file.is_file():
            raise FileNotFoundError(f"{cfg_file} is missing: is {path} a run directory of ./build/train?")
        actor = delivered_actor(json.loads(cfg_file.read_text()))
    return path / f"actor_{actor}.txt"


def load_run(run_dir, actor: str | None = None) -> Run:
    """Load RUN_DIR's config.json, actor_<actor>.txt ('last' or 'best'; None: the policy the run
    delivers, train.deliver) and log.jsonl."""
    path = pathlib.Path(run_dir)
    if not path.is_dir():
        raise FileNotFoundError(f"run directory {path} does not exist")
    cfg_file = path / "config.json"
    if not cfg_file.is_file():
        raise FileNotFoundError(f"{cfg_file} is missing: is {path} a run directory of ./build/train?")
    config = json.loads(cfg_file.read_text())
    params = params_from_dict(config.get("env", {}))
    actor_file = policy_file(path, actor or delivered_actor(config))
    if not actor_file.is_file():
        raise FileNotFoundError(f"{actor_file} is missing: the run has not evaluated a policy yet")
    mlp = _core.load_mlp(str(actor_file))
    episodes, evals, reference = [], [], None
    log = path / "log.jsonl"
    if log.is_file():
        for n, line in enumerate(log.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as e:
                raise ValueError(f"{log}:{n}: not valid JSON ({e})") from None
            kind = rec.get("type")
            if kind == "episode":
                episodes.append(rec)
            elif kind == "eval":
                evals.append(rec)
            elif kind == "reference":
                reference = rec
    return Run(path, config, params, mlp, episodes, evals, reference, actor_file)
