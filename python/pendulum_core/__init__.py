"""Inverted-pendulum model of human quiet standing: environments, replay buffers,
policy inference and closed-loop simulation (compiled core), plus sway analysis."""

from ._core import (
    BatchEnvironment,
    Context,
    Environment,
    Mlp,
    Params,
    PrioritizedReplayBuffer,
    ReplayBuffer,
    State,
    annealed_beta,
)
from .model.body import Body, body
from .model.params import load_preset, make_params, param_names, params_from_dict, params_to_dict, preset_names
from .model.simulation import ClassicalController, ContextPolicy, LinearController, Trajectory, pd_reference, simulate
from ._core import load_mlp, save_mlp

__all__ = [
    "BatchEnvironment",
    "Body",
    "ClassicalController",
    "Context",
    "ContextPolicy",
    "Environment",
    "LinearController",
    "Mlp",
    "Params",
    "PrioritizedReplayBuffer",
    "ReplayBuffer",
    "State",
    "Trajectory",
    "annealed_beta",
    "body",
    "load_mlp",
    "load_preset",
    "make_params",
    "save_mlp",
    "param_names",
    "params_from_dict",
    "params_to_dict",
    "pd_reference",
    "preset_names",
    "simulate",
]
__version__ = "0.1.0"

from .model import gym_env as _gym_env

_gym_env.register()
