"""python -m pendulum_core report RUN_DIR [--data DIR] [--out DIR] [--age-group G] [--vision V] [--surface S]

Simulates a trained run closed-loop (noise on, deterministic policy) over several seeds,
measures its sway like a force plate would, compares it with real people of one group, and
writes PNG figures, an animation and one page (report.md, and report.html with everything
embedded)."""

from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

import numpy as np

from .. import _core
from ..analysis.data import DataError, hbedb_trial_files, load_com_trajectory, load_hbedb_metadata, load_hbedb_trial
from ..analysis.markdown import fmt, markdown_to_html, md_text
from ..analysis.reference import builtin_reference, compare, reference_ranges
from ..model.render import render_frame
from . import protocol
from .runs import load_run

AGE_GROUPS, VISIONS, SURFACES = ("Young", "Old"), ("Open", "Closed"), ("Firm", "Foam")


def log(msg: str) -> None:
    print(f"[report] {msg}", file=sys.stderr, flush=True)


def write_gif(path: pathlib.Path, params, trajectory, *, t_skip_s: float, seconds: float = 10.0, fps: int = 20,
              lean_gain: float = 10.0) -> None:
    from PIL import Image

    step = max(1, int(round(trajectory.fs / fps)))
    k0 = int(t_skip_s * trajectory.fs)
    idx = range(k0, min(len(trajectory.t), k0 + int(seconds * trajectory.fs)), step)
    frames = [Image.fromarray(render_frame(params, trajectory.theta[k], cop=trajectory.cop[k],
                                           tau=trajectory.tau[k], size=320, lean_gain=lean_gain)) for k in idx]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)


def _param_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v) if isinstance(v, int) else f"{v:.6g}"


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)
    return a == b


def model_description(params) -> tuple[str, list[str]]:
    """Markdown describing `params`: a sentence on which fields differ from the defaults
    (pendulum_core.Params()), and a table of every field with its value, default and description
    (pendulum_core._core.param_fields(), so fields added to the core appear here by themselves)."""
    defaults = _core.Params()
    fields = _core.param_fields()
    changed = [(name, desc) for name, desc in fields if not _same(getattr(params, name), getattr(defaults, name))]
    if changed:
        diffs = "; ".join(f"`{name}` = {_param_value(getattr(params, name))} (default "
                          f"{_param_value(getattr(defaults, name))}: {md_text(desc)})" for name, desc in changed)
        summary = (f"The run's model (its `config.json`) differs from the defaults (`pendulum_core.Params()`) in "
                   f"{len(changed)} of {len(fields)} parameters: {diffs}.")
    else:
        summary = f"The run's model (its `config.json`) has all {len(fields)} parameters at their defaults " \
                  "(`pendulum_core.Params()`)."
    names = {name for name, _ in changed}
    rows = ["| parameter | value | default | description |", "|---|---|---|---|"]
    for name, desc in fields:
        value = _param_value(getattr(params, name))
        rows.append(f"| `{name}` | {f'**{value}**' if name in names else value} | "
                    f"{_param_value(getattr(defaults, name))} | {md_text(desc)} |")
    return summary, rows


def _real_trial(data_dir: pathlib.Path, group: tuple[str, str, str]):
    """The first HBEDB trial of the group (both axes), or None."""
    try:
        table = load_hbedb_metadata(data_dir / "hbedb" / "trials.csv")
        for path in hbedb_trial_files(data_dir):
            trial = load_hbedb_trial(path, table)
            if (trial.age_group, trial.vision, trial.surface) == group:
                return trial
    except (DataError, OSError) as e:
        log(f"no real trial: {e}")
    return None


def _real_traces(data_dir: pathlib.Path, group: tuple[str, str, str], group_name: str):
    """The first HBEDB trial of the group (AP COP, mm, and a label) and the recorded COM (or Nones)."""
    cop = com = None
    label = ""
    try:
        table = load_hbedb_metadata(data_dir / "hbedb" / "trials.csv")
        for path in hbedb_trial_files(data_dir):
            trial = load_hbedb_trial(path, table)
            if (trial.age_group, trial.vision, trial.surface) == group:
                cop, label = trial.ap_mm, f"HBEDB {trial.name}, subject {trial.subject}, {group_name}"
                break
        else:
            log(f"no raw HBEDB trial of {group_name} in {data_dir}: no real COP trace")
        com = load_com_trajectory(data_dir / "com" / "postureData.txt.gz")
    except (DataError, OSError) as e:
        log(f"no real traces: {e}")
    return cop, label, com


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core report", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", help="a run directory written by ./build/train")
    ap.add_argument("--data", help="the reference data folder (../shared/data); default: the built-in table")
    ap.add_argument("--out", help="output folder (default RUN_DIR/report)")
    ap.add_argument("--actor", choices=("last", "best"), default=None,
                    help="which saved policy (default: the one the run delivers, its train.deliver)")
    ap.add_argument("--seeds", type=int, default=protocol.DEFAULT.runs,
                    help=f"closed-loop runs (default {protocol.DEFAULT.runs})")
    ap.add_argument("--seconds", type=float, default=protocol.DEFAULT.seconds,
                    help=f"length of each run, s (default {protocol.DEFAULT.seconds:g})")
    ap.add_argument("--raw", action="store_true", help="measure model COP without the 10 Hz low-pass")
    ap.add_argument("--age-group", choices=AGE_GROUPS, default="Young", help="reference group's age (default Young)")
    ap.add_argument("--vision", choices=VISIONS, default="Open", help="reference group's eyes (default Open)")
    ap.add_argument("--surface", choices=SURFACES, default="Firm",
                    help="reference group's surface (default Firm; the raw trials and the built-in table are firm only)")
    ap.add_argument("--no-animation", action="store_true", help="leave out the animation (its GIF is the slowest part)")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    try:
        run = load_run(args.run_dir, args.actor)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        spec = protocol.Protocol(runs=args.seeds, seconds=args.seconds, lowpass_hz=None if args.raw else protocol.LOWPASS_HZ,
                                 age_group=args.age_group, vision=args.vision, surface=args.surface)
    except ValueError as e:
        print(f"error: --seeds, --seconds: {e}", file=sys.stderr)
        return 2
    group = spec.group
    try:
        if args.data:
            log(f"reference ranges from {args.data}")
            reference = reference_ranges(args.data, *group)
        else:
            reference = builtin_reference(*group)
    except (DataError, OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    ref_note = (f"{reference.group}; {reference.provenance}" if args.data
                else f"{reference.group}; the built-in table (python -m pendulum_core reference-table), {reference.provenance}")
    out = pathlib.Path(args.out) if args.out else run.path / "report"
    out.mkdir(parents=True, exist_ok=True)
    p = run.params
    lowpass_hz = spec.lowpass_hz

    classical = run.reference_controller
    mgl = p.mass * p.gravity * p.length
    classical_name = (f"classical controller (kp {classical.kp / mgl:.3g} m g l, kd {classical.kd / mgl:.3g} m g l s"
                      + (f", ki {classical.ki / mgl:.3g} m g l/s" if classical.ki else "")
                      + "".join(f"; {_core.AXIS_NAMES[axis].upper()} kp {kp / mgl:.3g}, kd {kd / mgl:.3g}"
                                for axis, (kp, kd, _) in enumerate(classical.gains) if axis > 0)
                      + ")")
    log(f"simulating {args.seeds} x {args.seconds:g} s of {run.path.name} ({run.actor_file.name}) and the {classical_name}")
    seeds = list(spec.seeds)
    ev = protocol.evaluate(p, run.actor, spec, reference=classical)
    model_runs, pd_runs, standing = ev.trajectories, ev.reference_trajectories, ev.standing
    cost, pd_cost = ev.mean_cost, ev.reference_cost
    floor, optimal = None, {}
    if p.w_tau > 0:  # the optimal-control floors of the linearised model (model.linear); without a torque
        # cost there are none: the linear model's gains grow without the saturation it leaves out
        from ..model import linear

        log("the linearised model's best static linear policy and LQG controller")
        try:
            floor = linear.best_static_policy(p, steps=int(round(args.seconds / p.dt)))
            optimal["best static linear policy"] = linear.static_controller(floor.K)
        except (ValueError, np.linalg.LinAlgError) as e:  # the report stands without it
            log(f"no best static linear policy for this model: {e}")
        try:
            optimal["LQG"] = linear.lqg_controller(p).controller
        except (ValueError, np.linalg.LinAlgError) as e:
            log(f"no LQG controller for this model: {e}")
    optimal_runs = {name: protocol.simulate_runs(p, policy, spec) for name, policy in optimal.items()}
    optimal_cost = {name: float(np.mean(np.concatenate([-t.reward for t in runs])))
                    for name, runs in optimal_runs.items()}
    optimal_sway = {}
    for name, runs in optimal_runs.items():
        up = [t for t in runs if not t.terminated]
        optimal_sway[name] = protocol.model_sway(up, t_skip_s=spec.t_skip_s, lowpass_hz=spec.lowpass_hz) if up else None

    figures: dict[str, pathlib.Path] = {}
    from ..analysis import plots

    def save(name, fig):
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110)  # an object-API Figure: no pyplot, nothing to close
        figures[name] = path

    rows, pd_rows, msway, pdsway = [], {}, None, None
    human_com, human_label = None, ""
    if standing:
        msway, pdsway = ev.sway, ev.reference_sway
        rows = compare(msway.values, reference)
        pd_rows = {c.name: c for c in compare(pdsway.values, reference)} if pdsway else {}
        human_cop = None
        if args.data:
            human_cop, human_label, human_com = _real_traces(pathlib.Path(args.data), group, reference.group)
        log("figures")
        save("sway", plots.sway_traces(standing[0], t_skip_s=spec.t_skip_s, human_cop_mm=human_cop,
                                       human_com_mm=None if human_com is None else human_com.ap_mm,
                                       human_label=human_label))
        save("psd", plots.psd_against_reference(msway.spectrum, reference, pd=pdsway.spectrum if pdsway else None))
        save("torque_velocity", plots.torque_and_velocity(standing[0], t_skip_s=spec.t_skip_s))
        if p.ml_axis and args.data:  # the two-axis model: its COP path beside the same person's
            person = _real_trial(pathlib.Path(args.data), group)
            if person is not None:
                ap_mm = protocol.cop_mm(standing[0], "ap", t_skip_s=spec.t_skip_s, lowpass_hz=lowpass_hz)
                ml_mm = protocol.cop_mm(standing[0], "ml", t_skip_s=spec.t_skip_s, lowpass_hz=lowpass_hz)
                save("statokinesigram", plots.statokinesigram(
                    ap_mm, ml_mm, person.ap_mm, person.ml_mm, model_label=f"{run.path.name}, run 1",
                    human_label=f"HBEDB {person.name}, subject {person.subject}"))
        if not args.no_animation:
            log("animation")
            write_gif(out / "animation.gif", p, standing[0], t_skip_s=spec.t_skip_s)
    save("learning", plots.learning_curves(run.episodes, run.evals, run.reference))

    # ---- the page ----
    out_of_range = [c for c in rows if c.within is False]
    model_summary, model_table = model_description(p)
    lines = [f"# Sway report: {run.path.name}", "",
             f"Policy `{run.actor_file.name}`; {args.seeds} closed-loop runs of {args.seconds:g} s (seeds "
             f"{seeds[0]}-{seeds[-1]}), motor noise on, no exploration noise; first {spec.t_skip_s:g} s discarded; "
             f"model COP {'low-passed at 10 Hz (zero-lag 4th-order Butterworth), as the reference data were' if lowpass_hz else 'raw (no low-pass)'}.",
             "",
             model_summary, "",
             f"- Survival: {len(standing)}/{len(model_runs)} runs stood for the whole {args.seconds:g} s.",
             f"- Mean cost per step: {cost:.3g} ({cost / pd_cost:.2f}x the {classical_name} under the same model and noise"
             + (f"; {cost / floor.cost:.2f}x the best static linear policy of the same observation and objective, "
                f"{floor.cost:.3g} on the linearised model over these runs" if floor else "") + ")."
             + "".join(f" The {name} of the linearised model, simulated on the model: {c:.3g} (the learned "
                       f"controller's is {cost / c:.2f}x), {sum(not t.terminated for t in optimal_runs[name])}/"
                       f"{len(optimal_runs[name])} runs stood." for name, c in optimal_cost.items()),
             f"- Reference group: {md_text(ref_note)}", ""]
    if rows:
        lines += ["## Measures against healthy people", "",
                  f"Reference group: {reference.group}.", "",
                  "| measure | unit | learned controller | classical controller | "
                  + "".join(f"{name} | " for name in optimal) + "p5 | p50 | p95 | within 5-95%? |",
                  "|---|---|---|---|" + "---|" * len(optimal) + "---|---|---|---|"]
        for c in rows:
            r = c.reference
            verdict = {True: "yes", False: "**no**", None: "n/a"}[c.within]
            note = f" ({c.note})" if c.note else ""
            pd_value = pdsway.values.get(c.name, float("nan")) if pdsway else float("nan")
            others = "".join(f"{fmt(x.values.get(c.name, float('nan')) if x else float('nan'))} | "
                             for x in optimal_sway.values())
            lines.append(f"| {md_text(c.label + note)} | {md_text(c.unit)} | {fmt(c.model)} | {fmt(pd_value)} | {others}"
                         f"{fmt(r.p5) if r else 'n/a'} | {fmt(r.p50) if r else 'n/a'} | {fmt(r.p95) if r else 'n/a'} | "
                         f"{verdict} |")
        n_raw = reference.ranges.get("ap_rms_mm")
        n_table = reference.ranges.get("resultant_velocity_mm_s")
        lines += ["", f"Percentiles are across subjects (n = {n_raw.n_subjects if n_raw else 0} with raw trials, "
                      f"{n_table.n_subjects if n_table else 0} in the dataset's table), each subject the median of "
                      "their trials; a verdict needs at least two subjects.", ""]
        lines += ["## How human-like is it?", "", *human_likeness(out_of_range, pd_rows), ""]
        com_rms, pd_com = (protocol.com_rms_mm(runs, t_skip_s=spec.t_skip_s) for runs in (standing, pd_runs))
        com_line = f"The COM sways {com_rms:.2f} mm RMS (classical controller {pd_com:.2f} mm)"
        if human_com is not None:
            person = float(np.std(human_com.ap_mm))
            com_line += (f"; the recorded person's COM ({human_com.name}, motion capture, another person than the "
                         f"COP trace) sways {person:.2f} mm RMS AP; the model's is {com_rms / person:.2g} times that")
        lines += [com_line + ".", ""]
    else:
        lines += ["**Every run fell**: no sway measures.", ""]
    captions = {
        "sway": "Sway versus time: model COP and COM" + (f" against a real person ({md_text(human_label)}; same scale)."
                                                         if human_label else "."),
        "psd": f"COP power spectral density against {reference.group}; model F50 and F80 marked.",
        "torque_velocity": "Ankle torque and angular velocity versus time.",
        "learning": "Learning curves from the trainer's log.",
        "statokinesigram": "Statokinesigram: the COP path, ML against AP, beside a real person's (same scale).",
    }
    for name in ("sway", "statokinesigram", "psd", "torque_velocity", "learning"):
        if name in figures:
            lines += [f"## {captions[name]}", "", f"![{name}]({figures[name].name})", ""]
    lines += ["## Model parameters", "", "Changed from the defaults in bold.", "", *model_table, ""]
    if (out / "animation.gif").exists():
        lines += ["## Animation", "", "10 s of run 1, lean and COP exaggerated 10x (sway is millimetres); red dot: "
                  "COP, triangle: COM projection, green arrow: applied torque.", "", "![animation](animation.gif)", ""]
    lines += ["---", "", f"Reference data: {md_text(reference.citation)}", ""]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    (out / "report.html").write_text(markdown_to_html(text, out, title=f"Sway report: {run.path.name}"))
    log(f"wrote {out / 'report.md'} and report.html ({time.perf_counter() - t_start:.1f} s)")
    return 0


def human_likeness(out_of_range, pd_rows) -> list[str]:
    """What the verdicts say, drawn from them alone: which measures are outside the range, and
    for which of those the classical controller on the same model is outside too."""
    if not out_of_range:
        return ["Within the healthy range on every comparable measure."]
    worst = ", ".join(f"{c.label} {fmt(c.model)} {c.unit} (people: {fmt(c.reference.p5)}-{fmt(c.reference.p95)})"
                      for c in out_of_range)
    out = [f"Outside the healthy range on {len(out_of_range)} of the comparable measures: {md_text(worst)}."]
    both = [c.label for c in out_of_range if pd_rows.get(c.name) and pd_rows[c.name].within is False]
    policy_only = [c.label for c in out_of_range if pd_rows.get(c.name) and pd_rows[c.name].within is True]
    if both:
        which = "every one of these" if len(both) == len(out_of_range) else md_text(", ".join(both))
        out.append(f"The classical controller, on the same model parameters and noise, is outside the "
                   f"range on {which} too: there the departure comes from the model (its parameters are listed "
                   "below), whatever the controller; fitting them to people is a separate piece of work.")
    if policy_only:
        out.append(f"On {md_text(', '.join(policy_only))} the classical controller is within the range and the learned "
                   "policy is not: there the learned controller is what departs.")
    return [" ".join(out)]


if __name__ == "__main__":
    sys.exit(main())
