"""The report of a fit: the fitted model against the person, with the report's figures.
Called by fit.write_outputs; writes convergence.png, psd.png, traces.png, report.md, report.html."""

from __future__ import annotations

import pathlib

import numpy as np

from ..analysis import distance as dist
from ..analysis import plots
from ..analysis.reference import MEASURES as MEASURE_LABELS
from ..analysis.markdown import fmt, markdown_to_html, md_text
from .runs import policy_file, reference_controller
from . import protocol


def _policy(problem, result):
    from ..model.params import params_from_dict

    params = params_from_dict(result.config.get("env", {}))
    if problem.controller == "classical":
        return params, reference_controller(result.config, params)
    if problem.controller == "lqg":
        from ..model.linear import lqg_controller

        return params, lqg_controller(params).controller
    if problem.context_policy:  # the context policy at the fitted values
        return params, problem.context_run().at(params)
    from .._core import load_mlp
    # the best candidate's first training (one per training seed)
    return params, load_mlp(str(policy_file(pathlib.Path(problem.work_dir) / problem.run_tags(result.best_tag)[0])))


# Gains are fitted in units of the body's m g h, passive stiffness and damping in SI: each is
# shown in the other too. name: (SI unit, the m g h unit's suffix).
_GAINS = {"kp": ("N m/rad", ""), "kd": ("N m s/rad", " s"), "ki": ("N m/(rad s)", "/s")}
_PASSIVE = {"stiffness": ("N m/rad", ""), "damping": ("N m s/rad", " s")}


def _other_units(name: str, value: float, mgh: float) -> str:
    """A gain in SI, or a passive stiffness or damping in units of m g h; "" for other parameters."""
    if name in _GAINS:
        return f"{fmt(value * mgh)} {_GAINS[name][0]}"
    if name in _PASSIVE:
        return f"{fmt(value / mgh)} m g h{_PASSIVE[name][1]}"
    return ""


def write_report(out: pathlib.Path, problem, target: dist.Target, result, *, trials=(), body=None,
                 held_out=None) -> None:
    """trials: the target's recordings (data.CopTrial), for the trace and the single-trial PSDs;
    body: fit.json's record of the model's body; held_out: the fitted model's Evaluation on the
    protocol's held-out seeds."""
    params, policy = _policy(problem, result)
    runs = protocol.simulate_analysed(params, policy, problem.seeds, problem.seconds)
    standing = [r for r in runs if not r.terminated]
    model = protocol.median_profile(standing) if standing else None

    bounds = {p.name: (p.low, p.high, p.log) for p in problem.free}
    fig = plots.fit_convergence(result.history, [p.name for p in problem.free], bounds)
    fig.savefig(out / "convergence.png", dpi=110)
    figures = ["convergence.png"]
    if model is not None and target.profile is not None:
        trial_psds = [dist.trial_profile(t).psd_mm2_hz for t in trials]
        plots.psd_against_target(model.f_hz, model.psd_mm2_hz, target.profile.f_hz, target.profile.psd_mm2_hz,
                                 target_label=target.name, trial_psds=trial_psds).savefig(out / "psd.png", dpi=110)
        first = trials[0] if trials else None
        plots.sway_traces(standing[0], t_skip_s=protocol.T_SKIP_S, human_cop_mm=None if first is None else first.ap_mm,
                          human_label="" if first is None else f"HBEDB {first.name}, {target.name}"
                          ).savefig(out / "traces.png", dpi=110)
        figures += ["psd.png", "traces.png"]

    lines = [f"# Fit: {md_text(target.name)}, {problem.controller} controller", ""]
    names = ", ".join(target.trials) if len(target.trials) <= 6 else \
        f"{', '.join(target.trials[:3])}, ... {target.trials[-1]}; subjects {', '.join(map(str, target.subjects))}"
    described = (f"the median of {len(target.trials)} trial(s) ({md_text(names)})" if target.profile is not None else
                 f"the population table's measures of {len(target.subjects)} subjects, no recorded trials")
    lines.append(f"Target: {md_text(target.name)}, {described}. Model: the median of {len(problem.seeds)} runs of "
                 f"{problem.seconds:g} s after {protocol.T_SKIP_S:g} s dropped, COP low-passed at "
                 f"{protocol.LOWPASS_HZ:g} Hz like the recordings.")
    lines.append("")
    runs_text = "; ".join(f"from {'the base' if i == 0 else 'a random point'}, population {r.popsize}: "
                          f"{r.evaluations} candidates, best {r.best:.4g}, stopped by {', '.join(r.stop)}"
                          for i, r in enumerate(result.runs))
    lines.append(f"CMA-ES: {result.evaluations} candidates in {result.generations} generations, "
                 f"{result.seconds:.1f} s, in {len(result.runs)} run(s) ({md_text(runs_text)}). "
                 f"The search {md_text(result.verdict())}.")
    lines.append("")
    lines.append(f"Distance reached: **{result.evaluation.distance:.4f}** on the fit's {len(problem.seeds)} "
                 f"simulation seeds" + ("." if held_out is None else
                 f"; **{held_out.distance:.4f}** on {len(protocol.HELD_OUT.seeds)} seeds the fit never used "
                 f"({protocol.HELD_OUT.seed0} and up)" + (f", where {held_out.fell} run(s) fell." if held_out.fell
                                                            else ".")))
    lines += ["", "## Measures", ""]
    if target.profile is not None:
        lines += ["| measure | model | person | ln(model/person) | term |", "|---|---|---|---|---|"]
    for m in dist.MEASURES if target.profile is not None else ():
        label, unit = MEASURE_LABELS[m][:2]
        mv = model.values[m] if model else float("nan")
        tv = target.profile.values[m]
        lines.append(f"| {label} ({unit}) | {fmt(mv)} | {fmt(tv)} | {np.log(mv / tv):+.3f} | "
                     f"{result.evaluation.terms.get(m, float('nan')):.4f} |")
    if target.profile is not None:
        lines.append(f"| log-PSD, {dist.PSD_BAND_HZ[0]:g}-{dist.PSD_BAND_HZ[1]:g} Hz | | | | "
                     f"{result.evaluation.terms.get('psd', float('nan')):.4f} |")
    if problem.ml_target is not None:
        lines += ["", "ML COP (a two-axis model):", "", "| measure | model | person | ln(model/person) | term |",
                  "|---|---|---|---|---|"]
        for m in dist.MEASURES:
            label, unit = MEASURE_LABELS[m][:2]
            mv = result.evaluation.values.get(f"ml:{m}", float("nan"))
            tv = problem.ml_target.values[m]
            lines.append(f"| {label.replace('AP', 'ML')} ({unit}) | {fmt(mv)} | {fmt(tv)} | {np.log(mv / tv):+.3f} | "
                         f"{result.evaluation.terms.get(f'ml:{m}', float('nan')):.4f} |")
        lines.append(f"| ML log-PSD | | | | {result.evaluation.terms.get('ml:psd', float('nan')):.4f} |")
    from .fit import population_conditions
    for prefix, population in population_conditions(problem):
        key = f"{prefix}:" if prefix else ""
        lines += ["", f"Population table: {md_text(population.name)}, the median over {len(population.subjects)} "
                      f"subjects of each subject's median; the model measured the dataset's way (both axes), "
                      f"weight {fmt(problem.population_weight)} per measure.", "",
                  "| measure | model | population | ln(model/population) | term |", "|---|---|---|---|---|"]
        for m, tv in population.values.items():
            label, unit = MEASURE_LABELS[m][:2]
            mv = result.evaluation.values.get(f"{key}population:{m}", float("nan"))
            lines.append(f"| {label} ({unit}) | {fmt(mv)} | {fmt(tv)} | {np.log(mv / tv):+.3f} | "
                         f"{result.evaluation.terms.get(f'{key}population:{m}', float('nan')):.4f} |")
    fell = len(runs) - len(standing)
    if fell:
        lines += ["", f"{fell} of {len(runs)} runs of the fitted model fell."]
    mgh = params.mass * params.gravity * params.length
    if body and "height_m" in body:
        lines += ["", f"Body: {md_text(body['source'])} ({fmt(body['height_m'])} m, {fmt(body['mass_kg'])} kg), "
                      f"by Winter's table: {fmt(params.mass)} kg above the ankles, centre "
                      f"of mass {fmt(params.length)} m above them, I {fmt(params.effective_inertia)} kg m^2 about "
                      f"them; m g h = {fmt(mgh)} N m/rad."]
    else:
        lines += ["", f"Body: the base config's ({fmt(params.mass)} kg, centre of mass {fmt(params.length)} m above "
                      f"the ankle); m g h = {fmt(mgh)} N m/rad."]
    lines += ["", "## Fitted parameters", "", "Gains are in units of this body's m g h; the last column gives them "
              "in SI, and the passive stiffness and damping in units of m g h.", "",
              "| parameter | value | range | scale | in other units |", "|---|---|---|---|---|"]
    for p in problem.free:
        v = result.best[p.name]
        edge = " (at a bound)" if min(abs(p.to_unit(v)), abs(1 - p.to_unit(v))) < 0.01 else ""
        lines.append(f"| {md_text(p.name)} | {fmt(v)}{edge} | {fmt(p.low)}-{fmt(p.high)} | "
                     f"{'log' if p.log else 'linear'} | {_other_units(p.name, v, mgh)} |")
    lines += ["", "The best config is `best_config.json`; every candidate is in `history.csv`.", ""]
    for f in figures:
        lines += [f"![{f}]({f})", ""]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    (out / "report.html").write_text(markdown_to_html(text, out, title=f"Fit: {target.name}"))
