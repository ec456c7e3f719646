"""Context policies (domain randomisation with context): one policy trained over ranges of model parameters,
with those parameters in its observation, so that a model with other values inside the ranges is
simulated with the same policy instead of trained for.

A trainer config's `context` section (`{"fields": [...], "low": [...], "high": [...], "log": [...]}`)
makes the trainer draw those model fields at every episode reset; the run directory's
config.json records it, and its actor takes the observation followed by the context's values
normalised to [-1, 1] (_core.Context.inputs).

    run = load_context_policy("runs/context")
    policy = run.at(params)          # raises ValueError outside the ranges
    tr = pc.simulate(params, policy=policy, duration=65, seed=1)"""

from __future__ import annotations

import json
import pathlib
from dataclasses import dataclass

from .. import _core
from .params import params_from_dict
from .simulation import ContextPolicy


def context_from_config(config: dict) -> _core.Context:
    """The Context of a resolved trainer config (its env is the base the fields are checked on)."""
    section = config.get("context", {})
    names = list(section.get("fields", []))
    logs = list(section.get("log", [])) or [False] * len(names)
    fields = list(zip(names, section.get("low", []), section.get("high", []), logs))
    return _core.Context(fields, params_from_dict(config.get("env", {})))


@dataclass(frozen=True)
class ContextPolicyRun:
    """A trained context policy: its actor, its context and the run's resolved config."""

    path: pathlib.Path
    config: dict
    context: _core.Context
    mlp: _core.Mlp

    @property
    def field_names(self) -> list[str]:
        return [f[0] for f in self.context.fields]

    def ranges(self) -> dict[str, tuple[float, float, bool]]:
        """name -> (low, high, log) of every context field."""
        return {name: (low, high, log) for name, low, high, log in self.context.fields}

    def base_params(self) -> _core.Params:
        return params_from_dict(self.config["env"])

    def at(self, params: _core.Params) -> ContextPolicy:
        """The policy at params' values of the context fields (ValueError outside the ranges)."""
        self.context.check_inside(params, "parameter")
        return ContextPolicy(self.mlp, tuple(float(x) for x in self.context.inputs(params)))


def load_context_policy(run_dir: str | pathlib.Path, actor: str | None = None) -> ContextPolicyRun:
    """A run directory of a training with a non-empty context section; its actor_<actor>.txt
    ('best' or 'last'; None: the policy the run delivers, its train.deliver)."""
    from ..experiments.runs import delivered_actor, policy_file  # the run directory's format

    path = pathlib.Path(run_dir)
    config_path = path / "config.json"
    if not config_path.is_file():
        raise ValueError(f"{path}: not a run directory (no config.json)")
    config = json.loads(config_path.read_text())
    if not config.get("context", {}).get("fields"):
        raise ValueError(f"{path}: its config has no context fields: not a context policy")
    context = context_from_config(config)
    actor_file = policy_file(path, actor or delivered_actor(config))
    mlp = _core.load_mlp(str(actor_file))
    obs = params_from_dict(config["env"]).observation_dim
    if mlp.input_dim != obs + context.size:
        raise ValueError(f"{actor_file}: takes {mlp.input_dim} inputs, but the observation has {obs} and the "
                         f"context {context.size}")
    return ContextPolicyRun(path, config, context, mlp)
