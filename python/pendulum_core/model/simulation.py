"""Closed-loop trajectories run in C++ (pendulum_core._core.simulate_*), returned as arrays.

Row k of a Trajectory is step k: the pre-step state at t = k*dt, the policy's action, the
torques and disturbance applied over the step, and COP/COM at its start (shared/spec/model.md,
"Signals for sway analysis"). The columns are the core's list (_core.column_fields())."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _core
from .params import params_from_dict


@dataclasses.dataclass(frozen=True)
class ClassicalController:
    """The classical controller of posture (Peterka 2002), on the model's delayed, noisy
    observation y: tau_nc = -kp*y_theta - kd*y_omega - ki*integral(y_theta) dt, on each axis with
    its own gains and its part of the observation. A model takes the gains of its axes."""

    gains: tuple[tuple[float, float, float], ...]  # per axis, AP first: kp N m/rad, kd N m s/rad, ki N m/(rad s)

    @classmethod
    def relative(cls, params: _core.Params, kp: float, kd: float, ki: float = 0.0, kp_ml: float | None = None,
                 kd_ml: float | None = None, ki_ml: float = 0.0) -> "ClassicalController":
        """Gains given in units of m*g*l: kp (1), kd (s), ki (1/s); kp_ml, kd_ml, ki_ml the ML axis's."""
        return cls.per_axis(params, [(kp, kd, ki)] + ([] if kp_ml is None else [(kp_ml, kd_ml, ki_ml)]))

    @classmethod
    def per_axis(cls, params: _core.Params, gains) -> "ClassicalController":
        """Gains per axis, AP first, each (kp, kd, ki) in units of m*g*l: kp (1), kd (s), ki (1/s)."""
        mgl = params.mass * params.gravity * params.length
        return cls(tuple(tuple(float(k) * mgl for k in axis) for axis in gains))

    @property
    def kp(self) -> float:
        """The AP axis's proportional gain, N m/rad."""
        return self.gains[0][0]

    @property
    def kd(self) -> float:
        """The AP axis's derivative gain, N m s/rad."""
        return self.gains[0][1]

    @property
    def ki(self) -> float:
        """The AP axis's integral gain, N m/(rad s)."""
        return self.gains[0][2]


@dataclasses.dataclass(frozen=True)
class ContextPolicy:
    """A context policy (trained with a `context` section) at fixed parameters: the actor sees the
    model's observation, then `inputs`, the context's values normalised to [-1, 1]
    (_core.Context.inputs; pendulum_core.context.load_context_policy builds one)."""

    mlp: _core.Mlp
    inputs: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class LinearController:
    """A linear time-invariant controller of the model's observation y with n states of its own:
    a = H z + D y,  z' = F z + E y,  z = Z y on the run's first observation (default 0): the LQG and
    static policies of model.linear. Shapes: F (n, n), E and Z (n, observation_dim),
    H (action_dim, n), D (action_dim, observation_dim)."""

    F: np.ndarray
    E: np.ndarray
    H: np.ndarray
    D: np.ndarray
    Z: np.ndarray | None = None


PD_REFERENCE_GAINS = (1.3, 0.3)  # kp/(m g l), kd/(m g l) in s: the hand-tuned reference of the thesis model


def pd_reference(params: _core.Params | None = None) -> ClassicalController:
    """The hand-tuned PD reference: kp = 1.3*m*g*l, kd = 0.3*m*g*l (s), no integral; the same
    gains on the ML axis when the model has it."""
    p = params or _core.Params()
    return ClassicalController.per_axis(p, [(*PD_REFERENCE_GAINS, 0.0)] * p.axes)


COLUMNS: tuple[tuple[str, str, str, int], ...] = tuple(_core.column_fields())  # (name, unit, description, axis)


def _fs(self) -> float:
    """Sampling rate, Hz."""
    return 1.0 / self.dt


def _duration(self) -> float:
    """Simulated time, s."""
    return len(self.t) * self.dt


def _on_axis(self, name: str, axis: int) -> np.ndarray | None:
    """A per-axis column by its AP name ("cop", "theta") on axis `axis` (0 AP, 1 ML), shape (n,);
    None where the model lacks the axis."""
    return getattr(self, _core.axis_name(name, axis))


# The columns of the axes after AP (axis 0; -1 marks the whole model's): None for a model without them.
ML_COLUMNS = tuple(name for name, _, _, axis in COLUMNS if axis > 0)

Trajectory = dataclasses.make_dataclass(
    "Trajectory",
    [(name, np.ndarray) for name, *_ in COLUMNS if name not in ML_COLUMNS] + [("terminated", bool), ("dt", float)]
    + [(name, np.ndarray | None, dataclasses.field(default=None)) for name in ML_COLUMNS],
    frozen=True,
    namespace={"fs": property(_fs), "duration": property(_duration), "on_axis": _on_axis, "__module__": __name__},
)
Trajectory.__doc__ = "One simulated run; every array has shape (n,).\n\n" + "\n".join(
    f"{name}: {description}, {unit}" for name, unit, description, _ in COLUMNS) + \
    "\nterminated: the body fell during the run\ndt: step, s\n" + \
    "The ML axis's columns are None for a model without the ML axis."


def simulate(
    params: _core.Params | dict | None = None,
    *,
    policy: ClassicalController | _core.Mlp | ContextPolicy | LinearController | None = None,
    actions: np.ndarray | None = None,
    duration: float | None = None,
    n_steps: int | None = None,
    seed: int = 0,
    xi: np.ndarray | None = None,
    theta0: float | None = None,
    omega0: float | None = None,
    stop_on_fall: bool = True,
) -> Trajectory:
    """Simulate a closed-loop (policy) or open-loop (actions) run in C++.

    params: Params or a dict of overrides of the defaults (may name a "preset").
    policy: ClassicalController, Mlp (trained actor), ContextPolicy or LinearController; default the PD reference
        (with the ML axis, the same relative gains on the ML axis unless the controller gives its own).
    actions: open-loop action sequence, shape (n,), or (n, 2) with the ML axis, instead of a policy.
    duration (s) or n_steps: run length for a policy (default 60 s).
    seed: draws the initial state from the reset distribution, then the noise.
    xi: standard-normal draws replacing the generator's, shape (n, params.noise_dim) or (n,)
        when the model draws one per step (the thesis's model).
    theta0, omega0: override the drawn initial state (rad, rad/s)."""
    if params is None:
        p = _core.Params()
    elif isinstance(params, dict):
        p = params_from_dict(params)
    else:
        p = params
        p.validate()
    common = dict(seed=seed, xi=xi, theta0=theta0, omega0=omega0, stop_on_fall=stop_on_fall)
    if actions is not None:
        if policy is not None or duration is not None or n_steps is not None:
            raise ValueError("give either actions or a policy with duration/n_steps, not both")
        raw = _core.simulate_actions(p, np.asarray(actions, dtype=float), **common)
    else:
        if duration is not None and n_steps is not None:
            raise ValueError("give duration or n_steps, not both")
        if n_steps is None:
            duration = 60.0 if duration is None else duration
            if not np.isfinite(duration) or duration < 0:
                raise ValueError(f"duration must be a finite number of seconds >= 0, got {duration!r}")
            n_steps = int(round(duration / p.dt))
        policy = pd_reference(p) if policy is None else policy
        if isinstance(policy, ClassicalController):
            if len(policy.gains) != p.axes:
                raise ValueError(f"the model has {p.axes} axes but the controller gains for {len(policy.gains)}")
            raw = _core.simulate_classical(p, np.asarray(policy.gains, dtype=float), n_steps, **common)
        elif isinstance(policy, _core.Mlp):
            raw = _core.simulate_mlp(p, policy, n_steps, **common)
        elif isinstance(policy, ContextPolicy):
            raw = _core.simulate_context(p, policy.mlp, list(policy.inputs), n_steps, **common)
        elif isinstance(policy, LinearController):
            Z = np.zeros(np.shape(policy.E)) if policy.Z is None else policy.Z
            raw = _core.simulate_linear(p, *(np.asarray(x, dtype=float) for x in (policy.F, policy.E, policy.H,
                                                                                 policy.D, Z)), n_steps, **common)
        else:
            raise TypeError(f"policy must be a ClassicalController, an Mlp, a ContextPolicy or a LinearController, "
                            f"got {type(policy).__name__}")
    return Trajectory(dt=p.dt, **raw)
