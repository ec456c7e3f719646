"""What the data identify: profiles of a fit's distance, one free parameter at a time.

A parameter's profile at a value v is the best model with that parameter held at v and every
other free parameter refitted (CMA-ES from the fitted values, a small step), scored, like a fit's
result, on simulation seeds the search never used (protocol.HELD_OUT).

Which values can the data not tell from the best? The target is a median over people (or over one
person's trials), and another sample of the same people would move it. So the target is rebuilt
from its people resampled with replacement, and for each resample the model at v and the best
model are compared with it: v's support is the fraction of resampled targets to which the model at
v is at least as close as the best model. The values with support of at least 5% are those that
some plausible sample of the same people would fit as well: a paired bootstrap, in which the
noise that the two models share (the target's) cancels. For a two-axis fit the target is its AP and
ML profiles and the population table's measures together (Measured): the recordings' trials (or
subjects) and the table's subjects are each resampled. A joint fit's conditions (eyes open and
closed) and their Romberg quotients are scored together (Joint), the same subjects drawn for all."""

from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass

import numpy as np

from ..analysis import distance as dist
from ..model.params import params_from_dict
from . import fit, protocol
from .runs import reference_controller

SUPPORT = 0.05  # the least support of a value inside the interval


@dataclass(frozen=True)
class Measured:
    """What a fit's distance compares, of a model or of a target: the AP profile, and for a
    two-axis fit the ML profile and the population table's three measures (None where the fit
    has none; the AP profile is None for a fit to the table alone)."""

    ap: dist.SwayProfile | None
    ml: dist.SwayProfile | None = None
    population: dict[str, float] | None = None


@dataclass(frozen=True)
class Joint:
    """All that a fit's distance compares, of a model or of a target: each condition's Measured
    ("" the fit's own condition, then each of Problem.also by name), and for a joint fit of eyes
    open and closed the Romberg quotients (a target's: the median of its subjects'; a model's:
    the ratio of its two conditions' measures)."""

    conditions: dict[str, Measured]
    quotients: dict[str, float] = dataclasses.field(default_factory=dict)

    @classmethod
    def of(cls, measured: Measured) -> "Joint":
        """A fit of one condition."""
        return cls({"": measured})


def target_of(problem: fit.Problem) -> Joint:
    """The problem's own targets, each in its condition."""
    def measured(target, ml_target, population):
        return Measured(target, ml_target, None if population is None else dict(population.values))

    conditions = {"": measured(problem.target, problem.ml_target, problem.population)}
    for c in problem.also:
        conditions[c.name] = measured(c.target, c.ml_target, c.population)
    return Joint(conditions, dict(problem.quotients))


def joint_distance(model: Measured, target: Measured, weights: dist.Weights = dist.Weights(),
                   population_weight: float = fit.POPULATION_WEIGHT) -> float:
    """The fit's distance of one condition: AP, ML and population terms, those the target has."""
    total = 0.0
    if target.ap is not None:
        total += dist.distance(model.ap, target.ap, weights).total
    if target.ml is not None:
        total += dist.distance(model.ml, target.ml, weights).total
    if target.population is not None:
        total += sum(population_weight * math.log(model.population[m] / v) ** 2 for m, v in target.population.items())
    return total


def problem_distance(model: Joint, target: Joint, weights: dist.Weights = dist.Weights(),
                     population_weight: float = fit.POPULATION_WEIGHT, quotient_weight: float = 1.0) -> float:
    """The fit's whole distance (fit.Problem.evaluate's): every condition's, plus
    w ln(model quotient / target quotient)^2 per quotient the target has."""
    total = sum(joint_distance(model.conditions[name], t, weights, population_weight)
                for name, t in target.conditions.items())
    return total + sum(quotient_weight * math.log(model.quotients[m] / q) ** 2 for m, q in target.quotients.items())


def distance_of(problem: fit.Problem, model: Joint) -> float:
    """A model's distance to the problem's own targets, weighted as the problem weights them."""
    return problem_distance(model, target_of(problem), problem.weights, problem.population_weight,
                            problem.quotient_weight)


def _condition_model(config: dict, seconds: float, target: Measured) -> Measured | None:
    """A classical config measured on the held-out seeds (median over runs; the ML profile and the
    population measures where `target` has them), or None if a run fell."""
    params = params_from_dict(config["env"])
    runs = protocol.simulate_analysed(params, reference_controller(config, params), protocol.HELD_OUT.seeds, seconds)
    if any(r.terminated for r in runs):
        return None
    ml = protocol.median_profile(runs, axis="ml") if target.ml is not None else None
    population = None
    if target.population is not None:
        per_run = [protocol.two_axis_measures(r) for r in runs]
        population = {m: float(np.median([r[m] for r in per_run])) for m in target.population}
    return Measured(protocol.median_profile(runs), ml, population)


def held_out_model(problem: fit.Problem, config: dict) -> Joint | None:
    """A classical config of `problem` measured on the held-out seeds in each of the problem's
    conditions, as its distance needs them, or None if a run fell."""
    target = target_of(problem)
    envs = {"": {}, **{c.name: c.env for c in problem.also}}
    conditions = {}
    for name, t in target.conditions.items():
        m = _condition_model({**config, "env": {**config.get("env", {}), **envs[name]}}, problem.seconds, t)
        if m is None:
            return None
        conditions[name] = m
    quotients = {}
    if problem.quotients:
        first, other = conditions[""].ap, conditions[problem.also[0].name].ap
        quotients = {m: other.values[m] / first.values[m] for m in problem.quotients}
    return Joint(conditions, quotients)


@dataclass(frozen=True)
class Profile:
    """One parameter's profile, shape (k,) over its grid."""

    parameter: str
    grid: np.ndarray  # (k,) the values it was held at, in its unit
    distance: np.ndarray  # (k,) the refitted model's distance on the held-out seeds
    fit_distance: np.ndarray  # (k,) the same on the search's own seeds
    low: float  # the search range (the fit's bounds)
    high: float
    log: bool
    models: tuple = ()  # (k,) the refitted models' held-out Joint (None where a run fell)
    configs: tuple = ()  # (k,) the refitted configs


@dataclass(frozen=True)
class Interval:
    """The values of one parameter that the data cannot tell from the best."""

    parameter: str
    best: float  # the grid value of the profile's minimum
    low: float  # the interval's ends (interpolated between grid points)
    high: float
    open_low: bool  # the interval reaches the search range's lower end: no lower limit from the data
    open_high: bool
    coarse: bool = False  # no grid value is supported: the values lie between the best one's neighbours

    @property
    def identified(self) -> bool:
        return not (self.open_low and self.open_high)

    def text(self, fmt: str = "{:.3g}") -> str:
        lo, hi = fmt.format(self.low), fmt.format(self.high)
        if not self.identified:
            return f"unidentified: the whole range {lo}–{hi}"
        if self.coarse:
            return f"inside {lo}–{hi} (narrower than the grid: no grid value but the best's neighbourhood fits)"
        if self.open_low:
            return f"at most {hi} (none lower excluded, down to {lo})"
        if self.open_high:
            return f"at least {lo} (none higher excluded, up to {hi})"
        return f"{lo}–{hi}"


def grid_of(p: fit.FreeParameter, points: int, low: float | None = None, high: float | None = None) -> np.ndarray:
    """`points` values over [low, high] (default the parameter's bounds), evenly on its scale."""
    lo, hi = (p.low if low is None else low), (p.high if high is None else high)
    return np.geomspace(lo, hi, points) if p.log else np.linspace(lo, hi, points)


def profile(problem: fit.Problem, best: dict[str, float], parameter: str, grid, *, max_evals: int = 200,
            sigma0: float = 0.1, seed: int = 0, ray=None, progress=None) -> Profile:
    """The profile of `parameter` over `grid`: at each value, the other free parameters refitted
    with `max_evals` candidates, then scored on the held-out seeds. The refits walk out from the
    grid value nearest best[parameter], each starting from its neighbour's solution (the fitted
    values for the first), so that the profile follows one valley rather than restarting in it."""
    names = [p.name for p in problem.free]
    if parameter not in names:
        raise ValueError(f"{parameter!r} is not a free parameter of the fit ({', '.join(names)})")
    spec = problem.free[names.index(parameter)]
    rest = tuple(p for p in problem.free if p.name != parameter)
    grid = np.asarray(grid, dtype=float)
    scale = np.log if spec.log else (lambda x: x)
    centre = int(np.argmin(np.abs(scale(grid) - scale(best.get(parameter, grid[len(grid) // 2])))))
    order = [centre, *range(centre + 1, len(grid)), *range(centre - 1, -1, -1)]
    start_of = {centre: {k: x for k, x in best.items() if k != parameter}}
    results: dict[int, tuple] = {}
    for done, i in enumerate(order):
        fixed = dataclasses.replace(problem, base_config=problem.config({parameter: float(grid[i])}), free=rest)
        result = fit.minimise(fixed, x0=start_of.get(i, start_of[centre]), sigma0=sigma0, max_evals=max_evals,
                              seed=seed, ray=ray)
        for neighbour in (i - 1, i + 1):  # the next step outwards starts here
            if neighbour not in start_of:
                start_of[neighbour] = dict(result.best)
        model = held_out_model(problem, result.config)
        held = fit.FALL_PENALTY if model is None else distance_of(problem, model)
        results[i] = (held, result.evaluation.distance, model, result.config)
        if progress:
            progress(parameter, done + 1, len(grid), float(grid[i]), held)
    held, fitted, models, configs = zip(*(results[i] for i in range(len(grid))))
    return Profile(parameter, grid, np.asarray(held), np.asarray(fitted), spec.low, spec.high, spec.log,
                   tuple(models), tuple(configs))


def with_point(p: Profile, value: float, distance: float, fit_distance: float, model, config) -> Profile:
    """`p` with one more point at `value`, in grid order: a model known there, such as the fitted
    preset itself, whose distance bounds the profile at its own value from above (a refit from
    a neighbour's solution need not find it again). Where the grid has `value` already, the
    closer of the two is kept."""
    grid, dist_, fitted = list(p.grid), list(p.distance), list(p.fit_distance)
    models, configs = list(p.models), list(p.configs)
    i = int(np.searchsorted(p.grid, value))
    if i < len(grid) and math.isclose(grid[i], value, rel_tol=1e-12):
        if distance >= dist_[i]:
            return p
        del grid[i], dist_[i], fitted[i], models[i], configs[i]
    grid.insert(i, value)
    dist_.insert(i, distance)
    fitted.insert(i, fit_distance)
    models.insert(i, model)
    configs.insert(i, config)
    return dataclasses.replace(p, grid=np.asarray(grid), distance=np.asarray(dist_), fit_distance=np.asarray(fitted),
                               models=tuple(models), configs=tuple(configs))


def bootstrap_targets(conditions, data_dir, *, resamples: int = 200, seed: int = 0, ml: bool = False,
                      quotients=()) -> list[Joint]:
    """The targets rebuilt `resamples` times from their people resampled with replacement.

    `conditions`: (name, recorded target or None, population target or None) per condition, as
    target_of names them ("" first). A recorded target's units are its subjects (each one's
    median of their trials) or, for one person, their trials; its ML profile (ml=True) comes
    from the same draw. Conditions of the same subjects (eyes open and closed) share each draw,
    and so do population groups of the same subjects; the table's draws are apart from the
    recordings'. `quotients`: the measures of a joint fit's Romberg quotients, eyes closed (the
    second condition) over open (the first), each draw's the median of its subjects' quotients
    (for one person, the ratio of the two drawn profiles)."""
    rng = np.random.default_rng(seed)
    pop_rng = np.random.default_rng([seed, 1])  # apart from the recordings' draws
    conditions = list(conditions)
    recorded, populations = {}, {}
    if any(t is not None for _, t, _ in conditions):
        trials = {t.name: t for t in dist.all_trials(data_dir)}
    for name, target, population in conditions:
        if target is not None:
            missing = [n for n in target.trials if n not in trials]
            if missing:
                raise ValueError(f"{target.name}: trials {missing} are not under {data_dir}")
            by_subject = len(target.subjects) > 1

            def units_of(axis, target=target, by_subject=by_subject):
                if by_subject:
                    return [dist.median_profile([dist.trial_profile(trials[n], axis=axis) for n in target.trials
                                                 if trials[n].subject == s]) for s in target.subjects]
                return [dist.trial_profile(trials[n], axis=axis) for n in target.trials]

            units = units_of("ap")
            if len(units) < 2:
                raise ValueError(f"{target.name}: one trial cannot be resampled")
            keys = tuple(sorted(target.subjects)) if by_subject else (name,)  # trials: each condition its own
            order = [sorted(target.subjects).index(s) for s in target.subjects] if by_subject else None
            recorded[name] = (keys, order, units, units_of("ml") if ml else None)
        if population is not None:
            from ..analysis.data import load_hbedb_metadata
            from ..analysis.population import per_subject_values

            table = load_hbedb_metadata(pathlib.Path(data_dir) / "hbedb" / "BDSinfoCOP.txt")
            populations[name] = (tuple(sorted(population.subjects)),
                                 [sorted(population.subjects).index(s) for s in population.subjects],
                                 per_subject_values(table, population.subjects, population.vision))
    ratios = None
    if quotients and len(conditions) >= 2 and conditions[0][1] is not None and len(conditions[0][1].subjects) > 1:
        from ..analysis.romberg import subject_romberg

        first = conditions[0][1]
        romberg = subject_romberg(data_dir, subjects=first.subjects, measures=tuple(quotients))
        ratios = (tuple(sorted(first.subjects)), {m: np.array([r[romberg.subjects.index(s)] for s in sorted(first.subjects)])
                                                  for m, r in romberg.ratios.items()})
    out = []
    for _ in range(resamples):
        picks: dict[tuple, np.ndarray] = {}  # the people drawn, by who they are: shared by their conditions

        def pick(keys, n, generator):
            if keys not in picks:
                picks[keys] = generator.integers(0, n, n)
            return picks[keys]

        drawn = {}
        for name, _, _ in conditions:
            ap = ml_ = population = None
            if name in recorded:
                keys, order, units, ml_units = recorded[name]
                idx = pick(keys, len(units), rng)
                chosen = idx if order is None else [order.index(i) for i in idx]  # sorted position -> unit
                ap = dist.median_profile([units[i] for i in chosen])
                if ml_units is not None:
                    ml_ = dist.median_profile([ml_units[i] for i in chosen])
            if name in populations:
                keys, order, values = populations[name]
                idx = pick(("population", *keys), len(keys), pop_rng)
                chosen = [order.index(i) for i in idx]
                population = {m: float(np.median(v[chosen])) for m, v in values.items()}
            drawn[name] = Measured(ap, ml_, population)
        q = {}
        if quotients:
            if ratios is not None:
                q = {m: float(np.median(r[picks[ratios[0]]])) for m, r in ratios[1].items()}
            else:
                first, other = drawn[conditions[0][0]].ap, drawn[conditions[1][0]].ap
                q = {m: other.values[m] / first.values[m] for m in quotients}
        out.append(Joint(drawn, q))
    return out


def support(p: Profile, best_model: Joint, targets: list[Joint], weights: dist.Weights = dist.Weights(),
            population_weight: float = fit.POPULATION_WEIGHT, quotient_weight: float = 1.0) -> np.ndarray:
    """(k,): per grid value, the fraction of `targets` to which its model is at least as close as
    best_model is."""
    def distances(model):
        return np.array([problem_distance(model, t, weights, population_weight, quotient_weight) for t in targets])

    best = distances(best_model)
    return np.asarray([0.0 if model is None else float(np.mean(distances(model) <= best)) for model in p.models])


def interval(p: Profile, support_: np.ndarray, level: float = SUPPORT) -> Interval:
    """The grid values whose support is at least `level`, with the ends interpolated (linearly in
    the support, on the parameter's scale) to where it crosses `level`. Where no grid value has
    that support (the best model found is off the grid), the interval is the bracket of the grid
    values next to the profile's lowest point: the supported values lie inside it."""
    s = np.asarray(support_, dtype=float)
    inside = np.flatnonzero(s >= level)
    if inside.size == 0:  # the best model lies between grid values: bracket it by the lowest one's neighbours
        i = int(np.argmin(p.distance))
        lo, hi = p.grid[max(i - 1, 0)], p.grid[min(i + 1, len(p.grid) - 1)]
        return Interval(p.parameter, float(p.grid[i]), float(lo), float(hi), False, False, coarse=True)
    i_best = int(inside[np.argmin(p.distance[inside])])
    first, last = int(inside[0]), int(inside[-1])
    scale = np.log if p.log else (lambda x: x)
    back = np.exp if p.log else (lambda x: x)
    x = scale(p.grid)

    def cross(i_in: int, i_out: int) -> float:
        if s[i_in] == s[i_out]:
            return float(p.grid[i_in])
        t = (s[i_in] - level) / (s[i_in] - s[i_out])
        return float(back(x[i_in] + np.clip(t, 0.0, 1.0) * (x[i_out] - x[i_in])))

    low = float(p.grid[0]) if first == 0 else cross(first, first - 1)
    high = float(p.grid[-1]) if last == len(s) - 1 else cross(last, last + 1)
    at_low = first == 0 and math.isclose(p.grid[0], p.low, rel_tol=1e-9)
    at_high = last == len(s) - 1 and math.isclose(p.grid[-1], p.high, rel_tol=1e-9)
    return Interval(p.parameter, float(p.grid[i_best]), low, high, at_low, at_high)
