"""Closed-loop trajectories run in C++ (pendulum_core._core.simulate_*), returned as arrays.

Row k of a Trajectory is step k: the pre-step state at t = k*dt, the torques applied over
the step, and COP/COM at its start (shared/spec/model.md, "Signals for sway analysis")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from .params import params_from_dict


@dataclass(frozen=True)
class LinearPolicy:
    """PD feedback on the lean: tau_nc = -kp*theta - kd*omega."""

    kp: float  # N m/rad
    kd: float  # N m s/rad


def pd_reference(params: _core.Params | None = None) -> LinearPolicy:
    """The hand-tuned PD reference: kp = 1.3*m*g*l, kd = 0.3*m*g*l (s)."""
    p = params or _core.Params()
    mgl = p.mass * p.gravity * p.length
    return LinearPolicy(kp=1.3 * mgl, kd=0.3 * mgl)


@dataclass(frozen=True)
class Trajectory:
    """One simulated run; every array has shape (n,)."""

    t: np.ndarray  # s
    theta: np.ndarray  # rad
    omega: np.ndarray  # rad/s
    action: np.ndarray  # policy output before clipping, dimensionless
    tau_nc: np.ndarray  # controller torque, N m
    tau: np.ndarray  # applied (noisy, filtered) torque, N m
    cop: np.ndarray  # centre of pressure, m
    com: np.ndarray  # centre of mass, m
    reward: np.ndarray  # per-step reward
    terminated: bool  # the body fell during the run
    dt: float  # s

    @property
    def fs(self) -> float:
        """Sampling rate, Hz."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Simulated time, s."""
        return len(self.t) * self.dt


def simulate(
    params: _core.Params | dict | None = None,
    *,
    policy: LinearPolicy | _core.Mlp | None = None,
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

    params: Params or a dict of overrides of the defaults.
    policy: LinearPolicy (PD) or Mlp (trained actor); default the PD reference.
    actions: open-loop action sequence, shape (n,), instead of a policy.
    duration (s) or n_steps: run length for a policy (default 60 s).
    seed: draws the initial state from the reset distribution, then the noise.
    xi: shape (n,) standard-normal draws replacing the generator's noise.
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
        if isinstance(policy, LinearPolicy):
            raw = _core.simulate_linear(p, policy.kp, policy.kd, n_steps, **common)
        elif isinstance(policy, _core.Mlp):
            raw = _core.simulate_mlp(p, policy, n_steps, **common)
        else:
            raise TypeError(f"policy must be a LinearPolicy or an Mlp, got {type(policy).__name__}")
    return Trajectory(dt=p.dt, **raw)
