"""The best classical controller for a model: the gains (kp, kd[, ki], in units of m g l) that
minimise the trainer's evaluation cost (mean of -reward per step over episodes of the reset
distribution, noise on), every episode surviving. A grid finds the stable region, Nelder-Mead
refines the best point. This is the baseline a learned controller is judged against."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from .. import _core
from .simulation import ClassicalController, simulate


@dataclass(frozen=True)
class ControllerCost:
    """A controller's evaluation: mean cost per step and the fraction of episodes survived."""

    mean_cost: float
    survival: float


@dataclass(frozen=True)
class TunedGains:
    """The best gains found, in units of m g l: kp (1), kd (s), ki (1/s)."""

    kp: float
    kd: float
    ki: float
    cost: ControllerCost
    grid_survived: int  # gain pairs of the grid that survived every episode
    grid_size: int

    def controller(self, params: _core.Params) -> ClassicalController:
        return ClassicalController.relative(params, self.kp, self.kd, self.ki)


def evaluate(params: _core.Params, controller: ClassicalController, *, seeds, seconds: float = 60.0) -> ControllerCost:
    """The trainer's evaluation (src/evaluation.cpp): episodes from seeds, cost over all steps taken."""
    costs, alive = [], 0
    for s in seeds:
        tr = simulate(params, policy=controller, duration=seconds, seed=int(s))
        costs.append(-tr.reward)
        alive += not tr.terminated
    return ControllerCost(float(np.mean(np.concatenate(costs))), alive / len(seeds))


def tune_gains(params: _core.Params, *, seeds=range(1000000, 1000005), seconds: float = 60.0,
               kp_grid=np.arange(0.8, 3.01, 0.1), kd_grid=np.arange(0.05, 1.21, 0.05),
               integral: bool = False) -> TunedGains:
    """Grid over (kp, kd), then Nelder-Mead over (kp, kd[, ki]) from the best surviving point.
    Defaults follow the trainer's evaluation (train.eval_seed 1000000, 5 episodes of 60 s)."""
    seeds = list(seeds)

    def cost(gains) -> float:
        kp, kd, ki = (*gains, 0.0)[:3]
        c = evaluate(params, ClassicalController.relative(params, kp, kd, ki), seeds=seeds, seconds=seconds)
        return c.mean_cost if c.survival == 1.0 else np.inf

    grid = [(cost((kp, kd)), kp, kd) for kp in kp_grid for kd in kd_grid]
    stable = [g for g in grid if np.isfinite(g[0])]
    if not stable:
        raise ValueError("no gain pair of the grid keeps every episode standing")
    _, kp0, kd0 = min(stable)
    x0 = [kp0, kd0, 0.0] if integral else [kp0, kd0]
    res = optimize.minimize(cost, x0, method="Nelder-Mead",
                            options=dict(xatol=1e-3, fatol=1e-6 * min(stable)[0], maxiter=200))
    kp, kd, ki = (*res.x, 0.0)[:3]
    best = evaluate(params, ClassicalController.relative(params, kp, kd, ki), seeds=seeds, seconds=seconds)
    return TunedGains(float(kp), float(kd), float(ki), best, len(stable), len(grid))
