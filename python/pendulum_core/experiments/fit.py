"""Fitting the model to a person: CMA-ES on the distance of distance.py, each generation on Ray.

    python -m pendulum_core fit --target subject:3 --controller classical
    python -m pendulum_core fit --target group:Young:Open --controller learned --free w_omega=0.01:1:log

A candidate is a set of free parameters, each in [low, high] (optionally on a log scale); CMA-ES
searches their unit cube (Hansen's `cma`, bounds by its own transform). Its value is the median
profile of `runs` closed-loop runs of (t_skip + seconds) s, under fixed seeds (common random
numbers, so that two candidates differ only by their parameters), against the target's profile.
A run that falls makes the candidate FALL_PENALTY + its fraction of fallen runs.

- classical: tau_nc = -kp y_theta - kd y_omega - ki int y_theta on the delayed, noisy observation;
  gains kp, kd, ki in units of m g l (1, s, 1/s). A candidate is a few C++ simulations.
- lqg: the optimum of the candidate's own objective (its reward weights w_omega, w_tau, w_rate):
  the LQG controller of the linearised model (model.linear), solved for each candidate, run in
  C++. No training: what a learner that reached its objective's optimum would do.
- learned: every candidate trains a controller with build/train on the base config plus the
  candidate's --set overrides (a dedicated controller per candidate), then simulates its final actor (as the report does).
  With --context-policy RUN_DIR, a candidate is only simulations of that run's context
  policy (pendulum_core.context) at the candidate's values; the free parameters are context fields
  inside the policy's ranges, and the base is the run's config.

A `population:` target adds a group of the population table (BDSinfoCOP.txt: 87 young, 76 old
subjects): the candidate's two-axis runs measured the dataset's way (ellipse area, resultant
velocity, mean frequency) against the group's medians, POPULATION_WEIGHT ln(model / group)^2 each,
beside a recorded target's profile; the body is then the population group's median.

Free parameters are model fields (`noise_amplitude`, `sensory_delay`, the reward weights
`w_omega`, `w_tau`, ...), the gains `kp`, `kd`, `ki`, or dotted trainer keys (`agent.actor_lr`).

Writes to --out: best_config.json (the base trainer config with the fit's values: the gains as
train.reference_kp/kd/ki), history.csv (one row per candidate), convergence.png, fit.json, and
report.md/.html against the person with the report's figures."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import pathlib
import shutil
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..analysis import distance as dist
from ..analysis.data import C3D_AXES
from ..analysis.population import PopulationTarget, parse_population_target, population_terms
from ..model.body import body
from ..model.params import param_names, params_from_dict
from .runs import policy_file, reference_controller
from ..model.simulation import PD_REFERENCE_GAINS
from ..paths import CONFIGS, DATA, RUNS
from . import configs, protocol, trainer

FALL_PENALTY = 100.0
GAINS = ("kp", "kd", "ki", "kp_ml", "kd_ml", "ki_ml")  # classical gains per axis, units of m g l


@dataclass(frozen=True)
class FreeParameter:
    name: str  # model field, kp/kd/ki, or a dotted trainer key
    low: float
    high: float
    log: bool = False  # searched on a log scale

    def to_unit(self, value: float) -> float:
        lo, hi, v = (np.log(x) for x in (self.low, self.high, value)) if self.log else (self.low, self.high, value)
        return float(np.clip((v - lo) / (hi - lo), 0.0, 1.0))

    def from_unit(self, u: float) -> float:
        u = float(np.clip(u, 0.0, 1.0))
        if u in (0.0, 1.0):  # the bounds exactly, not exp(log(x))
            return self.low if u == 0.0 else self.high
        if self.log:
            return float(np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low))))
        return self.low + u * (self.high - self.low)


def parse_free(spec: str) -> FreeParameter:
    """NAME=LOW:HIGH[:log]."""
    name, sep, rest = spec.partition("=")
    parts = rest.split(":")
    if not sep or len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] != "log"):
        raise ValueError(f"--free {spec!r}: expected NAME=LOW:HIGH or NAME=LOW:HIGH:log")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"--free {spec!r}: LOW and HIGH must be numbers") from None
    log = len(parts) == 3
    if not (np.isfinite(low) and np.isfinite(high) and low < high) or (log and low <= 0):
        raise ValueError(f"--free {spec!r}: need LOW < HIGH (and LOW > 0 on a log scale)")
    return FreeParameter(name, low, high, log)


# Default free parameters. Bounds: physiological ranges with room on each side, so that a fit
# that reaches one says the model lacks something. The loop delay is 50-300 ms (a lumped loop
# delay of 150-210 ms, or a neural delay of 85-130 ms beside a slow muscle). The muscle time
# constant is 30-300 ms: with the twitch (muscle_order 2) it is the contraction time, about 113 ms
# in young and 148 ms in older triceps surae (Sale et al. 1982; Davies & White 1983). Passive
# stiffness goes up to 600 N m/rad, about one m g h of an adult: short-range intrinsic stiffness
# is about 0.9 m g h (Loram & Lakie 2002) or 0.64 (Casadio et al. 2005), long-range passive
# stiffness far less (Loram, Maganaris & Lakie 2007), so the range covers both readings; passive
# damping up to 300 N m s/rad (a fit of the independent-channel model finds 69, Pasma et al. 2017). The
# noises reach down to where they no longer move the sway, and the slow disturbance's correlation
# time up to 200 s, beyond the 60 s of a trial.
COMMON_FREE = (
    FreeParameter("noise_amplitude", 0.01, 10.0, True),
    FreeParameter("muscle_time_constant", 0.03, 0.3, True),
    FreeParameter("sensory_delay", 0.05, 0.3),
    FreeParameter("sensory_noise_theta", 1e-6, 3e-3, True),
    FreeParameter("sensory_noise_omega", 1e-6, 3e-2, True),
    FreeParameter("slow_disturbance", 0.05, 10.0, True),
    FreeParameter("slow_time_constant", 0.3, 200.0, True),
    FreeParameter("stiffness", 1.0, 600.0, True),
    FreeParameter("damping", 0.1, 300.0, True),
)
# The gains in units of m g h: kp down to 0.1, where passive stiffness carries almost the whole body.
CLASSICAL_FREE = COMMON_FREE + (FreeParameter("kp", 0.1, 4.0, True), FreeParameter("kd", 0.05, 2.0, True))
# A joint fit of eyes open and closed adds the visual channel, which only the eyes-open model has
# (its noise spans the non-visual channel's range), and the sensory noise's correlation time. The
# eyes-closed weights are not among them: their F50 terms are piecewise constant, and the presets
# set them by a scan (the vision study); --free adds them.
VISION_FREE = (
    FreeParameter("sensory_noise_time_constant", 0.05, 10.0, True),
    FreeParameter("visual_noise_theta", 1e-6, 3e-3, True),
    FreeParameter("visual_noise_omega", 1e-6, 3e-2, True),
    FreeParameter("visual_extra_delay", 0.0, 0.2),  # vision's lag beyond the other channel's, s
)
# A fit with a foam-surface target adds the foam's sensory noise (env.on_foam), per axis; the
# ranges reach from no effect to well beyond the lean a person can sense (about 0.1 deg).
FOAM_FREE = (
    FreeParameter("foam_noise_theta", 1e-5, 3e-2, True),
    FreeParameter("foam_noise_omega", 1e-5, 0.3, True),
)
ML_FOAM_FREE = tuple(FreeParameter("ml_" + p.name, p.low, p.high, p.log) for p in FOAM_FREE)
# A two-axis model (env.ml_axis) adds its ML axis: passive stiffness and damping, motor noise, slow
# disturbance and the classical ML gains (sensory noise and delay are shared with the AP axis).
ML_FREE = (
    FreeParameter("ml_stiffness", 10.0, 1000.0, True),
    FreeParameter("ml_damping", 0.1, 300.0, True),  # as the AP axis's
    FreeParameter("ml_noise_amplitude", 0.05, 5.0, True),
    FreeParameter("ml_slow_disturbance", 0.05, 10.0, True),
    FreeParameter("ml_slow_time_constant", 0.5, 60.0, True),
    FreeParameter("kp_ml", 0.2, 4.0, True),  # below 1 the passive stiffness must make up the rest
    FreeParameter("kd_ml", 0.05, 2.0, True),
)
# The population table's three measures, each weighted so that together they count as much as
# the six measures of a recorded target's profile.
POPULATION_WEIGHT = 2.0
# Learned: the model's noises and muscle, the reward weights, and the actor's smoothness
# weights (CAPS, Mysore et al. 2021), which decide how much of its cost a policy buys with fast
# torque changes: a person's COP moves at 4-8 mm/s.
LEARNED_FREE = (
    FreeParameter("noise_amplitude", 0.1, 10.0, True),
    FreeParameter("muscle_time_constant", 0.02, 0.4, True),
    FreeParameter("slow_disturbance", 0.05, 10.0, True),
    FreeParameter("w_omega", 0.01, 10.0, True),
    FreeParameter("w_tau", 1e-4, 1.0, True),
    FreeParameter("agent.smooth_temporal", 0.3, 300.0, True),
    FreeParameter("agent.smooth_spatial", 0.1, 30.0, True),
)


# LQG: the objective's weights decide its optimum's sway (the model is the base's). A torque cost
# is needed: without one the linear model's gains grow without bound.
LQG_FREE = (
    FreeParameter("w_omega", 1e-3, 1e3, True),
    FreeParameter("w_tau", 1e-4, 1e3, True),
    FreeParameter("w_rate", 1e-2, 1e6, True),
)


_CONTEXT_RUNS: dict = {}  # run directory -> ContextPolicyRun, per process


@dataclass(frozen=True)
class Evaluation:
    distance: float
    terms: dict[str, float]  # distance.Distance.terms, empty when a run fell
    fell: int  # runs that fell
    values: dict[str, float]  # the model's median measures, empty when a run fell


@dataclass(frozen=True)
class Condition:
    """A further target of a joint fit, with the env values that put the model in its condition."""

    name: str  # a short label, the prefix of its terms and values in the history: "closed"
    env: dict  # e.g. {"eyes_closed": True}
    target: dist.SwayProfile | None  # None: the condition has only a population target
    population: PopulationTarget | None = None  # the population table's group in this condition
    ml_target: dist.SwayProfile | None = None  # a two-axis model: the recordings' ML COP profile


@dataclass
class Problem:
    """Everything a worker needs to evaluate a candidate (pickled to Ray once)."""

    controller: str  # classical, lqg or learned
    base_config: dict  # a trainer config (env may name a preset)
    free: tuple[FreeParameter, ...]
    target: dist.SwayProfile | None  # None: a fit to population targets alone
    weights: dist.Weights = field(default_factory=dist.Weights)
    seeds: tuple[int, ...] = (1, 2, 3, 4)
    seconds: float = 60.0  # analysed per run, after the protocol's transient
    train_exe: str = ""  # build/train ("": the repository's)
    work_dir: str = ""  # learned: where candidates train
    train_seeds: tuple[int, ...] = ()  # learned: train each candidate with these train.seed values and
    # score the mean distance (a recipe that works for one seed only scores badly); () = the base's seed
    also: tuple[Condition, ...] = ()  # a joint fit: more targets, each in its condition; the candidate's
    # distance is the sum over `target` and these, with the same free parameters in all
    quotients: dict[str, float] = field(default_factory=dict)  # a joint fit's target ratios, measure ->
    # also[0] / target (the data's median Romberg quotients); adds w ln(model ratio / this)^2 per measure
    quotient_weight: float = 1.0
    population: PopulationTarget | None = None  # the population table's group in the target's condition
    # (a two-axis model's runs measured the dataset's way), added to the distance with population_weight
    population_weight: float = POPULATION_WEIGHT
    ml_target: dist.SwayProfile | None = None  # a two-axis model: the target's ML COP profile, its terms "ml:..."
    context_policy: str = ""  # learned: a context policy's run directory; no training
    reuse_trained: bool = False  # learned: score the actors a candidate already trained (no training)

    def context_run(self):
        """The context policy, loaded once per process."""
        from ..model.context import load_context_policy

        key = str(pathlib.Path(self.context_policy).resolve())
        if key not in _CONTEXT_RUNS:
            _CONTEXT_RUNS[key] = load_context_policy(key)
        return _CONTEXT_RUNS[key]

    def values(self, unit_x) -> dict[str, float]:
        return {p.name: p.from_unit(u) for p, u in zip(self.free, unit_x)}

    def config(self, values: dict[str, float]) -> dict:
        """The base trainer config with `values` in place."""
        cfg = json.loads(json.dumps(self.base_config))
        for name, v in values.items():
            if name in GAINS:
                cfg.setdefault("train", {})[f"reference_{name}"] = v
            elif "." in name:
                section, key = name.split(".", 1)
                cfg.setdefault(section, {})[key] = v
            else:
                cfg.setdefault("env", {})[name] = v
        return cfg

    def evaluate(self, unit_x, tag: str = "") -> Evaluation:
        cfg = self.config(self.values(unit_x))
        evaluation = self._evaluate_config(cfg, self.target, tag, self.population, self.ml_target)
        first = evaluation
        for c in self.also:
            env_cfg = {**cfg, "env": {**cfg.get("env", {}), **c.env}}
            evaluation = _joint(evaluation, c.name, self._evaluate_config(env_cfg, c.target, f"{tag}-{c.name}",
                                                                          c.population, c.ml_target))
        if self.quotients and not evaluation.fell:
            other = self.also[0].name
            terms = {f"quotient:{m}": self.quotient_weight * math.log(
                evaluation.values[f"{other}:{m}"] / first.values[m] / q) ** 2 for m, q in self.quotients.items()}
            evaluation = Evaluation(evaluation.distance + sum(terms.values()), {**evaluation.terms, **terms},
                                    0, evaluation.values)
        return evaluation

    def _evaluate_config(self, cfg: dict, target: dist.SwayProfile | None, tag: str,
                         population: PopulationTarget | None = None,
                         ml_target: dist.SwayProfile | None = None) -> Evaluation:
        params = params_from_dict(cfg.get("env", {}))
        if self.controller == "classical":
            policy = reference_controller(cfg, params)
        elif self.controller == "lqg":
            from ..model import linear

            policy = linear.lqg_controller(params).controller
        elif self.context_policy:
            policy = self.context_run().at(params)
        else:
            evals = []
            for run_tag, seed in zip(self.run_tags(tag), self.train_seeds or (None,)):
                if seed is not None:
                    cfg.setdefault("train", {})["seed"] = seed
                policy = self._trained(run_tag) if self.reuse_trained else self._train(cfg, run_tag)
                evals.append(Evaluation(FALL_PENALTY + 1.0, {}, len(self.seeds), {}) if policy is None else
                             score(params, policy, target, seeds=self.seeds, seconds=self.seconds,
                                   weights=self.weights, population=population,
                                   population_weight=self.population_weight, ml_target=ml_target))
            return evals[0] if len(evals) == 1 else _mean_evaluation(evals)
        return score(params, policy, target, seeds=self.seeds, seconds=self.seconds, weights=self.weights,
                     population=population, population_weight=self.population_weight, ml_target=ml_target)

    def run_tags(self, tag: str) -> list[str]:
        """The run directories (under work_dir) of a learned candidate: one per training seed."""
        return [f"{tag}-s{s}" for s in self.train_seeds] if self.train_seeds else [tag]

    def _trained(self, tag: str):
        """The actor candidate `tag` trained (None where its training diverged)."""
        from .._core import load_mlp

        actor = policy_file(pathlib.Path(self.work_dir) / tag)
        return load_mlp(str(actor)) if actor.is_file() else None

    def _train(self, cfg: dict, tag: str):
        from .._core import load_mlp

        run_dir = pathlib.Path(self.work_dir) / tag
        if run_dir.exists():
            shutil.rmtree(run_dir)
        result = trainer.train(cfg, run_dir, train=self.train_exe or None, floor=False)  # nothing reads it here
        if result.status == "diverged":  # the losses went non-finite: a candidate that cannot be trained
            return None
        (run_dir / "checkpoint.pt").unlink(missing_ok=True)  # the replay buffer: tens of MB per candidate
        return load_mlp(str(policy_file(run_dir)))


def _joint(first: Evaluation, name: str, other: Evaluation) -> Evaluation:
    """Two conditions of one candidate: the summed distance; the other's terms and values prefixed."""
    fell = first.fell + other.fell
    return Evaluation(first.distance + other.distance,
                      {} if fell else {**first.terms, **{f"{name}:{k}": v for k, v in other.terms.items()}},
                      fell, {} if fell else {**first.values, **{f"{name}:{k}": v for k, v in other.values.items()}})


def _mean_evaluation(evals: list[Evaluation]) -> Evaluation:
    """Several trainings of one candidate: the mean distance and terms; values of those that stood."""
    standing = [e for e in evals if not e.fell]
    terms = ({k: float(np.mean([e.terms[k] for e in standing])) for k in standing[0].terms}
             if len(standing) == len(evals) else {})
    values = {k: float(np.mean([e.values[k] for e in standing])) for k in standing[0].values} if standing else {}
    return Evaluation(float(np.mean([e.distance for e in evals])), terms, sum(e.fell for e in evals), values)


def score(params, policy, target: dist.SwayProfile | None, *, seeds, seconds: float = 60.0,
          weights: dist.Weights = dist.Weights(), population: PopulationTarget | None = None,
          population_weight: float = POPULATION_WEIGHT, ml_target: dist.SwayProfile | None = None) -> Evaluation:
    """Distance of the median profile of closed-loop runs (one per seed) to the target; plus, for
    a two-axis model, that of their ML COP to `ml_target` (terms "ml:...") and the population
    terms of the same runs."""
    trajectories = protocol.simulate_analysed(params, policy, seeds, seconds)
    fell = sum(t.terminated for t in trajectories)
    if fell:
        return Evaluation(FALL_PENALTY + fell / len(seeds), {}, fell, {})
    terms, values = {}, {}
    if target is not None:
        model = protocol.median_profile(trajectories)
        d = dist.distance(model, target, weights)
        terms, values = dict(d.terms), dict(model.values)
    if ml_target is not None:
        model = protocol.median_profile(trajectories, axis="ml")
        d = dist.distance(model, ml_target, weights)
        terms.update({f"ml:{k}": v for k, v in d.terms.items()})
        values.update({f"ml:{k}": v for k, v in model.values.items()})
    if population is not None:
        more_terms, more_values = population_terms([protocol.two_axis_measures(t) for t in trajectories],
                                                   population, population_weight)
        terms, values = {**terms, **more_terms}, {**values, **more_values}
    total = float(sum(terms.values()))
    return Evaluation(total if np.isfinite(total) else float("inf"), terms, 0, values)


def simulated_target(params, policy, *, seeds, seconds: float = 60.0, name: str = "simulated person") -> dist.Target:
    """A stand-in person: the model itself, recorded like the model (the known-answer test)."""
    trajectories = protocol.simulate_analysed(params, policy, seeds, seconds)
    if any(t.terminated for t in trajectories):
        raise ValueError("the stand-in person fell")
    return dist.Target(name, protocol.median_profile(trajectories),
                       tuple(f"seed {s}" for s in seeds), ())


@dataclass(frozen=True)
class CmaRun:
    """One CMA-ES run of a fit: the first from the base config's values, each restart from a
    random point of the unit cube with twice the population (IPOP-CMA-ES, Auger & Hansen 2005)."""

    start: dict[str, float]  # the free parameters' values it started from
    popsize: int
    evaluations: int
    stop: dict  # why it stopped (CMA-ES's criteria: tolfun, tolflatfitness, maxfevals, ...)
    best: float  # its best distance


# Two runs from different starts whose best distances are within this factor found the same
# optimum: the fit has converged.
AGREEMENT = 1.05
# ... or within this much in absolute terms, for a best near 0 (a population fit with as many free
# parameters as measures): 0.005 is a 5% miss on two measures of weight 1.
AGREEMENT_ABS = 0.005


@dataclass(frozen=True)
class FitResult:
    best: dict[str, float]  # the free parameters' fitted values
    evaluation: Evaluation
    config: dict  # base config with best in place
    history: list[dict]  # one row per candidate
    evaluations: int
    generations: int
    seconds: float  # wall clock
    stop: dict  # why the last CMA-ES run stopped
    best_tag: str  # the best candidate's name (learned: its run directory under Problem.work_dir)
    runs: tuple[CmaRun, ...] = ()
    # With selection: the search's `select` best candidates scored again on protocol.SELECTION's
    # seeds, (tag, search distance, selection distance) each; `best` is the one best there.
    selection: tuple[tuple[str, float, float], ...] = ()

    @property
    def converged(self) -> bool:
        """Two runs from different starts reached the best distance within AGREEMENT (or AGREEMENT_ABS)."""
        bests = sorted(r.best for r in self.runs)
        return len(bests) >= 2 and (bests[1] <= AGREEMENT * bests[0] + 1e-12 or bests[1] - bests[0] <= AGREEMENT_ABS)

    def verdict(self) -> str:
        """One sentence on whether the search can be trusted."""
        if self.converged:
            return (f"converged: {len(self.runs)} CMA-ES runs, two of which reached the best distance within "
                    f"{AGREEMENT - 1:.0%} or {AGREEMENT_ABS:g}")
        if len(self.runs) < 2:
            return (f"did not converge: the budget ran out in the first CMA-ES run (stopped by "
                    f"{', '.join(self.stop)}); give more --max-evals")
        bests = sorted(r.best for r in self.runs)
        gap = f"{bests[1] / bests[0] - 1:.0%}" if bests[0] > AGREEMENT_ABS else f"{bests[1] - bests[0]:.3g}"
        return (f"did not converge: {len(self.runs)} CMA-ES runs from different starts, and the second best "
                f"({bests[1]:.4g}) is {gap} above the best ({bests[0]:.4g}); give more "
                f"--max-evals")


def minimise(problem: Problem, *, x0: dict[str, float] | None = None, sigma0: float = 0.25, popsize: int | None = None,
             max_evals: int = 1500, seed: int = 0, tolfun: float = 1e-3, ray=None, progress=None,
             on_generation=None, select: int = 0) -> FitResult:
    """CMA-ES over the unit cube of problem.free until max_evals candidates are spent: a run from
    x0 (default: the base config's values, clipped into the bounds), then, while the budget lasts,
    restarts from seeded random points with the population doubled each time (IPOP). With `ray`,
    each generation is evaluated in parallel tasks; on_generation(history) is called after each
    (to keep a partial history on disk). With `select` > 0 the search's `select` best distinct
    candidates (distinct_leaders) are scored again on protocol.SELECTION's seeds and the best there
    is the result: a candidate that won on its own runs' noise does not."""
    import cma

    start_values = base_values(problem) if x0 is None else {**base_values(problem), **x0}
    u_start = [p.to_unit(start_values[p.name]) for p in problem.free]
    rng = np.random.default_rng(seed)
    evaluate = _parallel_evaluator(problem, ray)
    history: list[dict] = []
    best: tuple[float, list[float], Evaluation, str] | None = None
    candidates: list[tuple[float, list[float], Evaluation, str]] = []  # every standing one, for the selection
    runs: list[CmaRun] = []
    t0 = time.perf_counter()
    generation = evaluations = 0
    pop = popsize or 4 + int(3 * math.log(len(problem.free)))  # CMA-ES's default to begin with
    while max_evals - evaluations >= pop:
        opts = {"bounds": [0.0, 1.0], "seed": seed + 1 + len(runs), "maxfevals": max_evals - evaluations,
                "verbose": -9, "tolfun": tolfun, "tolx": 1e-4, "popsize": pop}
        es = cma.CMAEvolutionStrategy(u_start, sigma0, opts)
        prefix = f"r{len(runs)}-" if runs else ""  # the first run's candidates keep their plain names
        run_best = math.inf
        run_generation = 0
        while not es.stop():
            xs = es.ask()
            tags = [f"{prefix}g{run_generation:03d}-c{i:02d}" for i in range(len(xs))]
            evals = evaluate(xs, tags)
            es.tell(xs, [e.distance for e in evals])
            for x, e, tag in zip(xs, evals, tags):
                history.append({"generation": generation, "restart": len(runs), "candidate": tag,
                                **problem.values(x), "distance": e.distance, "fell": e.fell,
                                **{f"term_{k}": v for k, v in e.terms.items()}})
                run_best = min(run_best, e.distance)
                if best is None or e.distance < best[0]:
                    best = (e.distance, list(x), e, tag)
                if select > 0 and not e.fell:
                    candidates.append((e.distance, list(x), e, tag))
            generation += 1
            run_generation += 1
            if progress:
                progress(generation, evaluations + es.countevals, best[0], time.perf_counter() - t0, max_evals)
            if on_generation:
                on_generation(history)
        evaluations += es.countevals
        runs.append(CmaRun(problem.values(u_start), pop, es.countevals, dict(es.stop()), run_best))
        pop *= 2
        u_start = list(rng.uniform(0.0, 1.0, len(problem.free)))
    if best is None:
        raise ValueError(f"max_evals {max_evals} is less than one generation ({pop} candidates)")
    selection = ()
    leaders = distinct_leaders(candidates, select)
    if leaders:
        chooser = dataclasses.replace(problem, seeds=tuple(protocol.SELECTION.seeds), reuse_trained=True)
        scored = [(chooser.evaluate(c[1], c[3]).distance, c) for c in leaders]
        selection = tuple((c[3], c[0], d) for d, c in scored)
        best = min(scored, key=lambda s: s[0])[1]
    values = problem.values(best[1])
    return FitResult(values, best[2], problem.config(values), history, evaluations, generation,
                     time.perf_counter() - t0, runs[-1].stop, best[3], tuple(runs), selection)


# Candidates closer than this in the unit cube (Euclidean, per free parameter's unit) count as one
# for the selection: the search's best are otherwise one point it converged on, many times over.
SELECTION_SPREAD = 0.05


def distinct_leaders(candidates, n: int, spread: float = SELECTION_SPREAD) -> list:
    """Up to n of (distance, unit x, ...) candidates, best first, each at least `spread` (times
    the square root of the dimension) from every better one kept."""
    kept: list = []
    for c in sorted(candidates, key=lambda c: c[0]):
        if len(kept) == n:
            break
        x = np.asarray(c[1])
        if all(np.linalg.norm(x - np.asarray(k[1])) >= spread * math.sqrt(x.size) for k in kept):
            kept.append(c)
    return kept


def rescore(problem: Problem, result: FitResult, seeds) -> Evaluation:
    """The fitted candidate scored again on other simulation seeds, with everything else of the
    fit's objective (conditions, quotients); a learned candidate's trained actors are reused."""
    unit_x = [p.to_unit(result.best[p.name]) for p in problem.free]
    return dataclasses.replace(problem, seeds=tuple(seeds), reuse_trained=True).evaluate(unit_x, result.best_tag)


def base_values(problem: Problem) -> dict[str, float]:
    cfg = problem.base_config
    params = params_from_dict(cfg.get("env", {}))
    out = {}
    for p in problem.free:
        if p.name in GAINS:
            default = dict(zip(("kp", "kd", "ki"), (*PD_REFERENCE_GAINS, 0.0)))[p.name.removesuffix("_ml")]
            out[p.name] = cfg.get("train", {}).get(f"reference_{p.name}", default)
        elif "." in p.name:
            section, key = p.name.split(".", 1)
            out[p.name] = cfg.get(section, {}).get(key, math.sqrt(p.low * p.high) if p.log else (p.low + p.high) / 2)
        else:
            out[p.name] = getattr(params, p.name)
        if p.log and out[p.name] <= 0:
            out[p.name] = p.low
    return out


def _parallel_evaluator(problem: Problem, ray):
    if ray is None:
        return lambda xs, tags: [problem.evaluate(x, t) for x, t in zip(xs, tags)]
    ref = ray.put(problem)
    workers = max(1, int(ray.cluster_resources().get("CPU", 1)))

    @ray.remote(num_cpus=1, max_retries=3)
    def chunk(problem, xs, tags):
        return [problem.evaluate(x, t) for x, t in zip(xs, tags)]

    def evaluate(xs, tags):
        # classical: one task per worker, a few ms each; learned: one training per task.
        n = len(xs) if problem.controller == "learned" and not problem.context_policy else min(workers, len(xs))
        parts = np.array_split(np.arange(len(xs)), n)
        futures = [chunk.remote(ref, [xs[i] for i in idx], [tags[i] for i in idx]) for idx in parts if idx.size]
        return [e for part in ray.get(futures) for e in part]

    return evaluate


# --- command line -------------------------------------------------------------------------

def validate_context_free(free, run) -> None:
    """A context policy's fit: every free parameter is a context field of the policy, inside its range."""
    ranges = run.ranges()
    for p in free:
        if p.name not in ranges:
            raise ValueError(f"--free {p.name}: not a context field of the policy {run.path} "
                             f"(its fields: {', '.join(ranges)})")
        low, high, _ = ranges[p.name]
        if p.low < low or p.high > high:
            raise ValueError(f"--free {p.name}={p.low:g}:{p.high:g}: outside the policy's context range "
                             f"[{low:g}, {high:g}] ({run.path})")


def context_free(run) -> tuple[FreeParameter, ...]:
    """A context policy's default free parameters: the policy's context fields over their ranges."""
    return tuple(FreeParameter(name, low, high, log) for name, (low, high, log) in run.ranges().items())


def validate_free(free, controller: str) -> None:
    names = set(param_names())
    seen = set()
    for p in free:
        if p.name in seen:
            raise ValueError(f"--free {p.name}: given twice")
        seen.add(p.name)
        if p.name in GAINS:
            if controller != "classical":
                raise ValueError(f"--free {p.name}: gains are free parameters of the classical controller only")
        elif "." in p.name:
            if controller != "learned":
                raise ValueError(f"--free {p.name}: trainer keys are free parameters of the learned controller only")
        elif p.name not in names:
            from ..model.params import _unknown
            raise _unknown(p.name, names, "free parameter")


def _condition_label(t: dist.Target, targets: list[dist.Target]) -> str:
    """The vision ("closed") where that tells the targets apart, else the whole spec-like name."""
    if len({x.vision for x in targets}) == len(targets):
        return t.vision.lower()
    return t.name.replace(" ", "_").replace(",", "")


@dataclass(frozen=True)
class JointConditions:
    """A fit's targets in their conditions, as Problem holds them."""

    population: PopulationTarget | None  # the population group in the first target's condition
    ml_target: dist.SwayProfile | None  # the first target's ML COP (a two-axis model)
    also: tuple[Condition, ...]  # each further target, then each population group of another vision
    quotients: dict[str, float]  # eyes open then closed of the same subjects: their median Romberg quotients


def condition_env(vision: str, surface: str) -> dict:
    """The env values that put the model in a condition: its eyes, and the foam's sensory noise."""
    return {"eyes_closed": vision == "Closed", "on_foam": surface == "Foam"}


def population_stand_in(p: PopulationTarget) -> dist.Target:
    """A population group as the first target of a fit without recordings: its condition and body, no profile."""
    return dist.Target(p.name, None, (), p.subjects, p.vision, p.height_m, p.mass_kg, surface=p.surface)


def joint_conditions(target: dist.Target, targets: list[dist.Target], populations: list[PopulationTarget], *,
                     two_axis: bool, data_dir, romberg_weight: float = 1.0) -> JointConditions:
    """`target` (the first of `targets`, or a population's stand-in without recordings) and the rest,
    each in its own condition (the eyes closed for an eyes-closed one); the population groups go
    with the recorded target of their vision, or stand as conditions of their own."""
    labels = [_condition_label(t, targets) for t in targets]
    if len(set(labels)) < len(labels):
        raise ValueError(f"--target {[t.name for t in targets]}: the same target twice")
    by_condition = {(p.vision, p.surface): p for p in populations}
    main_population = by_condition.pop((target.vision, target.surface), None)
    ml = (lambda t: t.ml_profile) if two_axis else (lambda t: None)  # a two-axis model fits both COPs
    also = tuple(Condition(label, condition_env(t.vision, t.surface), t.profile,
                           by_condition.pop((t.vision, t.surface), None), ml(t))
                 for label, t in zip(labels[1:], targets[1:]))
    also += tuple(Condition(f"population-{p.vision.lower()}" + ("-foam" if p.surface == "Foam" else ""),
                            condition_env(p.vision, p.surface), None, p) for p in by_condition.values())
    quotients = {}
    if (len(targets) == 2 and [t.vision for t in targets] == ["Open", "Closed"] and romberg_weight > 0 and
            set(targets[0].subjects) == set(targets[1].subjects)):
        from ..analysis.romberg import subject_romberg

        quotients = subject_romberg(data_dir, subjects=targets[0].subjects).median
    return JointConditions(main_population, ml(target) if targets else None, also, quotients)


def write_outputs(out: pathlib.Path, problem: Problem, target: dist.Target, result: FitResult, meta: dict,
                  trials=(), also: tuple[dist.Target, ...] | list = ()) -> dict:
    """Writes best_config.json, history.csv, fit.json and the report; returns fit.json's content."""
    from .fit_report import write_report

    out.mkdir(parents=True, exist_ok=True)
    trainer.write_atomically(out / "best_config.json", json.dumps(result.config, indent=2) + "\n")
    write_history(out / "history.csv", result.history)
    held_out = rescore(problem, result, protocol.HELD_OUT.seeds)
    summary = {**meta, "target": {"name": target.name, "trials": list(target.trials), "subjects": list(target.subjects),
                                  "values": target.profile.values if target.profile else None},
               "best": result.best, "distance": result.evaluation.distance, "terms": result.evaluation.terms,
               "held_out": {"seeds": list(protocol.HELD_OUT.seeds), "distance": held_out.distance,
                            "fell": held_out.fell, "values": held_out.values},
               "converged": result.converged, "verdict": result.verdict(),
               "selection": {"seeds": list(protocol.SELECTION.seeds),
                             "candidates": [{"candidate": t, "distance": d, "selection_distance": sd}
                                            for t, d, sd in result.selection]} if result.selection else None,
               "runs": [dataclasses.asdict(r) | {"stop": {k: (v if isinstance(v, (int, float, str)) else str(v))
                                                         for k, v in r.stop.items()}} for r in result.runs],
               "model_values": result.evaluation.values, "evaluations": result.evaluations,
               "generations": result.generations, "seconds": round(result.seconds, 2),
               "stop": {k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in result.stop.items()},
               "free": [dataclasses.asdict(p) for p in problem.free],
               "also": [{"name": t.name, "label": c.name, "env": c.env, "trials": list(t.trials),
                         "subjects": list(t.subjects), "values": t.profile.values}
                        for c, t in zip([c for c in problem.also if c.target is not None], also)],
               "population": [{"name": p.name, "condition": prefix or "target", "subjects": len(p.subjects),
                               "values": p.values, "weight": problem.population_weight}
                              for prefix, p in population_conditions(problem)]}
    trainer.write_atomically(out / "fit.json", json.dumps(summary, indent=2) + "\n")
    write_report(out, problem, target, result, trials=trials, body=meta.get("body"), held_out=held_out)
    return summary


def population_conditions(problem: Problem) -> list[tuple[str, PopulationTarget]]:
    """The fit's population targets with the prefix of their terms ("" for the target's condition)."""
    return ([("", problem.population)] if problem.population else []) + \
        [(c.name, c.population) for c in problem.also if c.population is not None]


def write_history(path: pathlib.Path, history: list[dict]) -> None:
    """One CSV row per candidate, replaced atomically."""
    columns = list(dict.fromkeys(k for row in history for k in row))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, restval="")
    writer.writeheader()
    writer.writerows(history)
    trainer.write_atomically(path, buf.getvalue())


def apply_body(base: dict, target: dist.Target) -> dict:
    """Puts the target's body (Winter's table, from a subject's height and mass or a group's
    medians) into base["env"]: mass, length, inertia. Returns fit.json's record of it (SI units;
    mgh in N m/rad)."""
    if target.height_m is None or target.mass_kg is None:
        raise ValueError(f"{target.name}: no height and mass to build a body from (give --height and --mass, or "
                         f"--body base)")
    person = body(target.height_m, target.mass_kg)
    base.setdefault("env", {}).update(person.params())
    source = ("the person's own (as given)" if not target.subjects else
              f"subject {target.subjects[0]}'s own" if len(target.subjects) == 1
              else f"the median height and mass of {len(target.subjects)} subjects")
    return {"source": source, "height_m": person.height_m, "mass_kg": person.mass_kg, "mass": person.mass,
            "com_height": person.com_height, "inertia": person.inertia,
            "mgh": person.mgh(params_from_dict(base["env"]).gravity)}


def _is_json(text: str) -> bool:
    try:
        json.loads(text)
        return True
    except ValueError:
        return False


def _two_axis_base(path: str | None, overrides=()) -> bool:
    """Whether the base config (default: the fit's) models the ML axis; False where it cannot be read
    (the error comes when the base is loaded)."""
    try:
        base = _load_base(path or str(CONFIGS / "studies" / "delayed" / "delayed.json"), overrides)
    except ValueError:
        return False
    return params_from_dict(base.get("env", {})).axes == 2


def _load_base(path: str, overrides=()) -> dict:
    if not pathlib.Path(path).is_file():
        raise ValueError(f"--base {path}: no such config file")
    try:
        cfg = configs.load_config(path, overrides)  # its recipe and its preset's controller gains in place
    except ValueError as e:
        raise ValueError(f"--base {path}: {e}") from None
    params_from_dict(cfg.get("env", {}))  # fails early, naming the key
    return cfg


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core fit", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--target", action="append", default=None,
                    help="subject:N[:Open|Closed] or group:Young|Old[:Open|Closed] (required); repeat it for a "
                         "joint fit, e.g. eyes open and closed, whose summed distance is minimised with the same "
                         "parameters (the visual channel's noise added to the default free list). "
                         "population:Young|Old[:Open|Closed[:Firm|Foam]] adds the population table's group "
                         "(BDSinfoCOP.txt; a foam group puts the model on foam and frees the foam's noise: "
                         "ellipse area, resultant velocity, mean frequency, the dataset's way) to a fit of recorded "
                         "trials: the base must be a two-axis model (whose free list has the ML axis, and which fits "
                         "the recordings' ML COP too), and the body is the population group's median")
    ap.add_argument("--population-weight", type=float, default=POPULATION_WEIGHT,
                    help="weight of each population-table measure's w ln(model/population)^2 "
                         f"(default {POPULATION_WEIGHT:g}: the three count as much as a profile's six measures)")
    ap.add_argument("--romberg-weight", type=float, default=1.0,
                    help="a joint fit of eyes open and closed: weight of w ln(model quotient / data quotient)^2 "
                         "per measure, the data's quotient being the median over its subjects (0 = off)")
    ap.add_argument("--controller", choices=("classical", "lqg", "learned"), default="classical",
                    help="classical: the PD; lqg: the optimum of the candidate's objective (no training); "
                         "learned: a trained actor per candidate")
    ap.add_argument("--base", default=None,
                    help="trainer config to start from (default configs/studies/delayed/delayed.json)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a key of the base config, as train --set does (e.g. env.muscle_order=2)")
    ap.add_argument("--recording", action="append", default=None, metavar="FILE",
                    help="instead of --target, a lab's own COP recording (CSV with a header row, or a C3D file "
                         "by its .c3d suffix; repeatable: the median of their profiles), resampled to 100 Hz and "
                         "low-passed at 10 Hz")
    ap.add_argument("--time-column", default="time", help="--recording: the time column, s ('' with --rate)")
    ap.add_argument("--ap-column", default="ap", help="--recording: the AP COP column")
    ap.add_argument("--ml-column", default="ml", help="--recording: the ML COP column")
    ap.add_argument("--unit", default="mm", choices=("mm", "cm", "m"), help="--recording: the COP's unit")
    ap.add_argument("--rate", type=float, default=None, help="--recording: sampling rate, Hz (without a time column)")
    ap.add_argument("--plate", type=int, default=0,
                    help="--recording of a .c3d: the force platform's index in FORCE_PLATFORM (0 = the first); "
                         "a C3D file's units and rate are its own")
    ap.add_argument("--ap-axis", choices=C3D_AXES, default="x",
                    help="--recording of a .c3d: the lab axis the person faces along (AP); ML is the other "
                         "horizontal axis, the vertical the plate's normal")
    ap.add_argument("--height", type=float, default=None, help="--recording: the person's standing height, m")
    ap.add_argument("--mass", type=float, default=None, help="--recording: the person's body mass, kg")
    ap.add_argument("--body", choices=("target", "base"), default=None,
                    help="the model's body (mass, COM height, inertia about the ankle): the target's, from a "
                         "subject's height and mass or a group's medians by Winter's table (the default), or the "
                         "base config's (the default for a context policy, which was trained on its own)")
    ap.add_argument("--free", action="append", default=None, metavar="NAME=LOW:HIGH[:log]",
                    help="a free parameter (repeatable); default: the controller's list (see --list-free)")
    ap.add_argument("--fix", action="append", default=[], metavar="NAME",
                    help="drop a parameter from the default free list (repeatable)")
    ap.add_argument("--list-free", action="store_true", help="print the default free parameters and exit")
    ap.add_argument("--data", default=str(DATA), help="folder with hbedb/")
    ap.add_argument("--out", default=None, help="output folder (default runs/fits/TARGET-CONTROLLER)")
    ap.add_argument("--runs", type=int, default=4, help="model runs per candidate (seeds 1..N)")
    ap.add_argument("--seconds", type=float, default=60.0, help="analysed seconds per run, after 5 s dropped")
    ap.add_argument("--max-evals", type=int, default=None, help="candidates (default 1500 classical, 48 learned)")
    ap.add_argument("--popsize", type=int, default=None)
    ap.add_argument("--sigma0", type=float, default=0.25, help="initial CMA-ES step, in units of each range")
    ap.add_argument("--select", type=int, default=None,
                    help="score the search's N best candidates again on 10 other seeds and keep the best there "
                         "(default 10 classical, 0 learned; 0 = the search's best)")
    ap.add_argument("--seed", type=int, default=0, help="seeds CMA-ES")
    ap.add_argument("--workers", type=int, default=None, help="local Ray workers (default: every core)")
    ap.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray)")
    ap.add_argument("--no-ray", action="store_true", help="evaluate in this process")
    ap.add_argument("--train", help="build/train (learned controller; default: the repository's)")
    ap.add_argument("--train-seeds", default="", metavar="S,S,...",
                    help="learned: train every candidate with each of these train.seed values, score the mean")
    ap.add_argument("--context-policy", default=None, metavar="RUN_DIR",
                    help="learned: simulate this context policy at each candidate instead of training "
                         "(free parameters: its context fields, default all over their ranges; base: its config)")
    args = ap.parse_args(argv)
    population_specs = [t for t in args.target or [] if t.startswith("population:")]
    profile_specs = [t for t in args.target or [] if not t.startswith("population:")]
    defaults = {"classical": CLASSICAL_FREE, "lqg": LQG_FREE}.get(args.controller, LEARNED_FREE)
    visions = {spec.split(":")[2] if spec.count(":") >= 2 else "Open" for spec in args.target or []}
    if len(profile_specs) > 1 or len(visions) > 1:
        defaults = defaults + VISION_FREE
    on_foam = any(spec.split(":")[3:4] == ["Foam"] for spec in args.target or [])
    if on_foam:
        defaults = defaults + FOAM_FREE
    # A two-axis model's ML axis: its classical gains and passive terms, and on foam the ML foam noise.
    ml_defaults = (ML_FREE if args.controller == "classical" else ()) + (ML_FOAM_FREE if on_foam else ())
    if args.list_free and _two_axis_base(args.base, args.set):
        defaults = defaults + ml_defaults
    if args.list_free:
        for p in defaults:
            print(f"{p.name}={p.low:g}:{p.high:g}{':log' if p.log else ''}")
        return 0
    if (bool(profile_specs) and bool(args.recording)) or not (profile_specs or args.recording or population_specs):
        ap.error("give --target or --recording (one of them; a population: target adds to either, or stands alone)")
    try:
        context_run = None
        if args.context_policy:
            from ..model.context import load_context_policy

            if args.controller != "learned":
                raise ValueError("--context-policy: a context policy is a learned controller (--controller learned)")
            if args.base or args.train_seeds:
                raise ValueError("--context-policy: the base is the policy's own config, and nothing is trained "
                                 "(no --base, no --train-seeds)")
            context_run = load_context_policy(args.context_policy)
            defaults = context_free(context_run)
        base_path = str(context_run.path / "config.json") if context_run else (
            args.base or str(CONFIGS / "studies" / "delayed" / "delayed.json"))
        two_axis = context_run is None and _two_axis_base(base_path, args.set)
        if two_axis:
            defaults = defaults + ml_defaults
        free = tuple(parse_free(s) for s in args.free) if args.free else defaults
        unknown_fix = [n for n in args.fix if n not in {p.name for p in free}]
        if unknown_fix:
            raise ValueError(f"--fix {unknown_fix}: not free parameters ({[p.name for p in free]})")
        free = tuple(p for p in free if p.name not in args.fix)
        validate_free(free, args.controller)
        if context_run is not None:
            validate_context_free(free, context_run)
        if len(free) < 2:  # Hansen's cma fails on one dimension
            raise ValueError(f"--free: CMA-ES needs at least 2 free parameters, got {[p.name for p in free]} (for "
                             f"one parameter, its profile: python -m pendulum_core study profiles)")
            base = json.loads(json.dumps(context_run.config))  # resolved by the trainer that wrote it
        else:
            base = _load_base(base_path, args.set)
        train_exe = ""
        if args.controller == "learned" and context_run is None:
            train_exe = str(trainer.find_train(args.train))
            sets = dict(x.split("=", 1) for x in args.set if "=" in x)
            base = trainer.resolve(base_path, {k: json.loads(v) if _is_json(v) else v for k, v in sets.items()},
                                   train=train_exe)  # every trainer default, so that x0 is the base's
        if args.recording:
            from ..analysis.data import load_cop_c3d, load_cop_csv

            recordings = [load_cop_c3d(path, plate=args.plate, ap_axis=args.ap_axis)
                          if pathlib.Path(path).suffix.lower() == ".c3d" else
                          load_cop_csv(path, time=args.time_column or None, ap=args.ap_column, ml=args.ml_column,
                                       unit=args.unit, rate_hz=args.rate) for path in args.recording]
            targets = [dist.recording_target(recordings, height_m=args.height, mass_kg=args.mass)]
        else:
            recordings = None
            targets = [dist.parse_target(spec, args.data) for spec in profile_specs]
        populations = [parse_population_target(spec, args.data) for spec in population_specs]
        if populations and params_from_dict(base.get("env", {})).axes != 2:
            raise ValueError(f"--target {population_specs[0]}: the population table's measures are two-axis "
                             f"(ellipse area, resultant velocity); the base {base_path} has no ML axis (env.ml_axis: "
                             f"use a two-axis base such as configs/studies/two_axes/default_2d.json)")
        if len({(p.vision, p.surface) for p in populations}) < len(populations):
            raise ValueError(f"--target {population_specs}: the same population condition twice")
        if not np.isfinite(args.population_weight) or args.population_weight <= 0:
            raise ValueError(f"--population-weight must be a number > 0, got {args.population_weight}")
        # Without recorded trials the first population target is the fit's own condition (no profile).
        target = targets[0] if targets else population_stand_in(populations[0])
        if two_axis and any(t.ml_profile is None for t in targets):
            raise ValueError(f"{next(t.name for t in targets if t.ml_profile is None)}: no ML COP to fit a two-axis "
                             f"model to (the ML column is constant); use a one-axis base")
        conditions = joint_conditions(target, targets, populations, two_axis=two_axis, data_dir=args.data,
                                      romberg_weight=args.romberg_weight)
        # Each target is fitted in its own condition: the model's eyes are closed for an eyes-closed one.
        base.setdefault("env", {}).update(condition_env(target.vision, target.surface))
        own_body = (args.body or ("base" if context_run is not None else "target")) == "target"
        # The body of a fit with the population table is its group's: the larger sample.
        record = apply_body(base, populations[0] if populations else target) if own_body else {"source": "base config"}
        if args.runs < 1:
            raise ValueError(f"--runs must be >= 1, got {args.runs}")
        try:
            train_seeds = tuple(int(x) for x in args.train_seeds.split(",") if x.strip())
        except ValueError:
            raise ValueError(f"--train-seeds {args.train_seeds!r}: expected integers separated by commas") from None
        if train_seeds and args.controller != "learned":
            raise ValueError("--train-seeds: only a learned controller is trained")
    except (ValueError, FileNotFoundError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    label = '+'.join(args.target) if args.target else f"recording-{pathlib.Path(args.recording[0]).name.split('.')[0]}"
    out = pathlib.Path(args.out or RUNS / "fits" / f"{label.replace(':', '-').lower()}-{args.controller}")
    out.mkdir(parents=True, exist_ok=True)
    problem = Problem(args.controller, base, free, target.profile if targets else None, seeds=tuple(range(1, args.runs + 1)),
                      seconds=args.seconds, train_exe=train_exe,
                      work_dir=str((out / "candidates").resolve()), train_seeds=train_seeds,
                      also=conditions.also, quotients=conditions.quotients, quotient_weight=args.romberg_weight,
                      population=conditions.population, population_weight=args.population_weight,
                      ml_target=conditions.ml_target,
                      context_policy=str(context_run.path.resolve()) if context_run else "")
    max_evals = args.max_evals or (1500 if args.controller in ("classical", "lqg") or context_run else 48)
    log = lambda msg: print(f"[fit] {msg}", file=sys.stderr, flush=True)  # noqa: E731
    described = [f"{t.name} ({len(t.trials)} trials)" for t in targets] + \
        [f"{p.name} ({len(p.subjects)} subjects)" for p in populations]
    log(f"target: {' + '.join(described)}; {args.controller} controller"
        f"{' (context policy ' + str(context_run.path) + ')' if context_run else ''}; "
        f"{len(free)} free parameters: {', '.join(p.name for p in free)}")
    if "height_m" in record:
        log(f"body: {record['source']} ({record['height_m']:.3g} m, {record['mass_kg']:.3g} kg): {record['mass']:.1f} "
            f"kg above the ankles, centre of mass {record['com_height']:.3f} m above them, I {record['inertia']:.1f} "
            f"kg m^2, m g h {record['mgh']:.0f} N m/rad")
    ray = None
    if not args.no_ray:
        from . import cluster
        ray = cluster.start(args.address, args.workers)
        log(cluster.describe(ray))

    last = [-1e9]

    def progress(generation, evals, best, elapsed, budget):
        if elapsed - last[0] < 2.0 and evals < budget:  # a line every 2 s at most
            return
        last[0] = elapsed
        left = elapsed / evals * max(0, budget - evals)
        log(f"generation {generation}: {evals}/{budget} candidates, best distance {best:.4f}, "
            f"{elapsed:.1f} s, at most ~{left:.0f} s left")

    select = args.select if args.select is not None else (10 if args.controller in ("classical", "lqg") else 0)
    result = minimise(problem, sigma0=args.sigma0, popsize=args.popsize, max_evals=max_evals, seed=args.seed,
                      ray=ray, progress=progress, on_generation=lambda h: write_history(out / "history.csv", h),
                      select=select)
    meta = {"controller": args.controller, "base": base_path, "body": record,
            "runs": args.runs, "seconds_per_run": args.seconds,
            "cma_seed": args.seed, "context_policy": problem.context_policy or None, "command": " ".join(["python -m pendulum_core fit", *(argv or sys.argv[1:])])}
    trials = recordings or [t for t in dist.all_trials(args.data) if t.name in target.trials]
    summary = write_outputs(out, problem, target, result, meta, trials,
                            also=[t for c, t in zip(problem.also, targets[1:]) if c.target is not None])
    held = summary["held_out"]
    log(f"best distance {result.evaluation.distance:.4f} on the fit's {args.runs} seeds, {held['distance']:.4f} on "
        f"{len(held['seeds'])} held-out seeds, after {result.evaluations} candidates in {result.seconds:.1f} s; "
        f"wrote {out}/best_config.json, history.csv, convergence.png, report.html")
    if result.selection:
        log(f"kept {result.best_tag}, the best of the search's {len(result.selection)} best candidates on the "
            f"{protocol.SELECTION.runs} selection seeds ({min(r[2] for r in result.selection):.4f} there)")
    log(("" if result.converged else "warning: ") + result.verdict())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
