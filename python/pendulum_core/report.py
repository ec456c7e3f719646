"""python -m pendulum_core.report RUN_DIR [--data DIR] [--out DIR]

Simulates a trained run closed-loop (noise on, deterministic policy) over several seeds,
measures its sway like a force plate would, compares it with real people, and writes PNG
figures, an animation and one page (report.md, and report.html with everything embedded)."""

from __future__ import annotations

import argparse
import base64
import html
import pathlib
import sys
import time

import numpy as np

from .data import DataError, hbedb_trial_files, load_com_trajectory, load_hbedb_metadata, load_hbedb_trial
from .reference import builtin_reference, compare, model_sway, reference_ranges
from .render import render_frame
from .runs import load_run
from .simulation import pd_reference, simulate


def log(msg: str) -> None:
    print(f"[report] {msg}", file=sys.stderr, flush=True)


def write_gif(path: pathlib.Path, params, trajectory, *, seconds: float = 10.0, fps: int = 20,
              lean_gain: float = 10.0) -> None:
    from PIL import Image

    step = max(1, int(round(trajectory.fs / fps)))
    k0 = int(5 * trajectory.fs)
    idx = range(k0, min(len(trajectory.t), k0 + int(seconds * trajectory.fs)), step)
    frames = [Image.fromarray(render_frame(params, trajectory.theta[k], cop=trajectory.cop[k],
                                           tau=trajectory.tau[k], size=320, lean_gain=lean_gain)) for k in idx]
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)


def fmt(x: float) -> str:
    if x is None or not np.isfinite(x):
        return "n/a"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:,.0f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core.report", description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", help="a run directory written by ./build/train")
    ap.add_argument("--data", help="the reference data folder (../shared/data); default: the built-in table")
    ap.add_argument("--out", help="output folder (default RUN_DIR/report)")
    ap.add_argument("--actor", choices=("last", "best"), default="last", help="which saved policy (default last)")
    ap.add_argument("--seeds", type=int, default=5, help="closed-loop runs (default 5)")
    ap.add_argument("--seconds", type=float, default=60.0, help="length of each run, s (default 60)")
    ap.add_argument("--raw", action="store_true", help="measure model COP without the 10 Hz low-pass")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    try:
        run = load_run(args.run_dir, args.actor)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.seeds < 1 or not args.seconds > 10:
        print("error: --seeds must be >= 1 and --seconds > 10", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out) if args.out else run.path / "report"
    out.mkdir(parents=True, exist_ok=True)
    p = run.params
    lowpass_hz = None if args.raw else 10.0

    log(f"simulating {args.seeds} x {args.seconds:g} s of {run.path.name} (actor_{args.actor}) and the PD reference")
    seeds = [2000 + i for i in range(args.seeds)]
    model_runs = [simulate(p, policy=run.actor, duration=args.seconds, seed=s) for s in seeds]
    pd_runs = [simulate(p, policy=pd_reference(p), duration=args.seconds, seed=s) for s in seeds]
    standing = [t for t in model_runs if not t.terminated]
    falls = len(model_runs) - len(standing)
    cost = float(np.mean(np.concatenate([-t.reward for t in model_runs])))
    pd_cost = float(np.mean(np.concatenate([-t.reward for t in pd_runs])))

    if args.data:
        log(f"reference ranges from {args.data}")
        try:
            reference = reference_ranges(args.data)
        except (DataError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
    else:
        reference = builtin_reference()
    ref_note = (f"{reference.group}; {reference.provenance}" if args.data
                else f"{reference.group}; the built-in table (tools/make_reference_table.py), {reference.provenance}")

    figures: dict[str, pathlib.Path] = {}
    from . import plots

    def save(name, fig):
        path = out / f"{name}.png"
        fig.savefig(path, dpi=110)  # an object-API Figure: no pyplot, nothing to close
        figures[name] = path

    rows, msway, pdsway = [], None, None
    if standing:
        msway = model_sway(standing, lowpass_hz=lowpass_hz)
        pdsway = model_sway(pd_runs, lowpass_hz=lowpass_hz)
        rows = compare(msway.values, reference)
        human_cop = human_com = None
        human_label = ""
        if args.data:
            try:
                table = load_hbedb_metadata(pathlib.Path(args.data) / "hbedb" / "trials.csv")
                for path in hbedb_trial_files(args.data):
                    trial = load_hbedb_trial(path, table)
                    if (trial.age_group, trial.vision, trial.surface) == ("Young", "Open", "Firm"):
                        human_cop, human_label = trial.ap_mm, f"HBEDB {trial.name}, subject {trial.subject}, young, eyes open"
                        break
                human_com = load_com_trajectory(pathlib.Path(args.data) / "com" / "postureData.txt.gz").ap_mm
            except (DataError, OSError) as e:
                log(f"no real traces: {e}")
        log("figures")
        save("sway", plots.sway_traces(standing[0], human_cop_mm=human_cop, human_com_mm=human_com,
                                       human_label=human_label))
        save("psd", plots.psd_against_reference(msway.spectrum, reference, pd=pdsway.spectrum))
        save("torque_velocity", plots.torque_and_velocity(standing[0]))
        log("animation")
        write_gif(out / "animation.gif", p, standing[0])
    save("learning", plots.learning_curves(run.episodes, run.evals, run.reference))

    # ---- the page ----
    out_of_range = [c for c in rows if c.within is False]
    lines = [f"# Sway report: {run.path.name}", "",
             f"Policy `actor_{args.actor}.txt`; {args.seeds} closed-loop runs of {args.seconds:g} s (seeds "
             f"{seeds[0]}-{seeds[-1]}), motor noise on, no exploration noise; first 5 s discarded; model COP "
             f"{'low-passed at 10 Hz (zero-lag 4th-order Butterworth), as the reference data were' if lowpass_hz else 'raw (no low-pass)'}.",
             "",
             f"Model: noise c = {p.noise_amplitude:.3g} N m, filter lambda = {p.filter_factor}, "
             f"m = {p.mass} kg, l = {p.length} m, b = {p.damping}, k = {p.stiffness}.", "",
             f"- Survival: {len(standing)}/{len(model_runs)} runs stood for the whole {args.seconds:g} s.",
             f"- Mean cost per step: {cost:.3g} ({cost / pd_cost:.2f}x the PD reference under the same noise).",
             f"- Reference group: {ref_note}", ""]
    if rows:
        lines += ["## Measures against healthy people", "",
                  "| measure | unit | model | PD reference | p5 | p50 | p95 | within 5-95%? |",
                  "|---|---|---|---|---|---|---|---|"]
        for c in rows:
            r = c.reference
            verdict = {True: "yes", False: "**no**", None: "n/a"}[c.within]
            note = f" ({c.note})" if c.note else ""
            pd_value = pdsway.values.get(c.name, float("nan"))
            lines.append(f"| {c.label}{note} | {c.unit} | {fmt(c.model)} | {fmt(pd_value)} | "
                         f"{fmt(r.p5) if r else 'n/a'} | {fmt(r.p50) if r else 'n/a'} | {fmt(r.p95) if r else 'n/a'} | "
                         f"{verdict} |")
        lines += ["", f"Percentiles are across subjects (n = {reference.ranges['ap_rms_mm'].n_subjects} with raw "
                      f"trials, {reference.ranges['resultant_velocity_mm_s'].n_subjects} in the dataset's table), "
                      "each subject the median of their trials.", ""]
        lines += ["## How human-like is it?", ""]
        if out_of_range:
            worst = ", ".join(f"{c.label} {fmt(c.model)} {c.unit} (people: {fmt(c.reference.p5)}-{fmt(c.reference.p95)})"
                              for c in out_of_range)
            lines.append(f"Outside the healthy range on {len(out_of_range)} of "
                         f"{sum(c.within is not None for c in rows)} comparable measures: {worst}.")
        else:
            lines.append("Within the healthy range on every comparable measure.")
        com_rms = float(np.mean([np.std(t.com[int(5 * t.fs):]) for t in standing]) * 1e3)
        pd_com = float(np.mean([np.std(t.com[int(5 * t.fs):]) for t in pd_runs if not t.terminated]) * 1e3)
        size = ("millimetres, the order of healthy sway" if com_rms >= 1.0 else
                "under a millimetre: the controller holds the body stiffer than people do")
        lines += ["", f"The COM sways {com_rms:.2f} mm RMS (PD reference {pd_com:.2f} mm; the recorded person's "
                      f"COM: 4.4 mm AP): {size}. The COP is where the model departs most from people: the motor "
                      "noise is white at 100 Hz and the filter passes most of it, so the COP moves fast and at "
                      "high frequency. Under the thesis settings (c = sqrt(40) N m, lambda = 0.83) even the "
                      "hand-tuned PD controller has this problem (its column above), so it is the noise model "
                      "before the learned controller that makes the sway unhuman. Making the default model "
                      "human-like (noise, filter, delay) is the fitting problem, a separate piece of work.", ""]
    else:
        lines += ["**Every run fell**: no sway measures.", ""]
    captions = {
        "sway": "Sway versus time: model COP and COM against a real person (same scale).",
        "psd": "COP power spectral density against the reference group; model F50 and F80 marked.",
        "torque_velocity": "Ankle torque and angular velocity versus time.",
        "learning": "Learning curves from the trainer's log.",
    }
    for name in ("sway", "psd", "torque_velocity", "learning"):
        if name in figures:
            lines += [f"## {captions[name]}", "", f"![{name}]({figures[name].name})", ""]
    if (out / "animation.gif").exists():
        lines += ["## Animation", "", "10 s of run 1, lean and COP exaggerated 10x (sway is millimetres); red dot: "
                  "COP, triangle: COM projection, green arrow: applied torque.", "", "![animation](animation.gif)", ""]
    lines += ["---", f"Reference data: {reference.citation}", ""]
    (out / "report.md").write_text("\n".join(lines))
    (out / "report.html").write_text(markdown_to_html(lines, out))
    log(f"wrote {out / 'report.md'} and report.html ({time.perf_counter() - t_start:.1f} s)")
    return 0


def markdown_to_html(lines: list[str], folder: pathlib.Path) -> str:
    """The report's own small Markdown subset as one HTML page with the images embedded."""
    body, table = [], []

    def flush_table():
        if table:
            head, *rest = table
            body.append("<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in head) + "</tr>")
            for r in rest:
                body.append("<tr>" + "".join(f"<td>{cell(c)}</td>" for c in r) + "</tr>")
            body.append("</table>")
            table.clear()

    def cell(text):
        text = html.escape(text)
        while "**" in text:
            text = text.replace("**", "<b>", 1).replace("**", "</b>", 1)
        return text.replace("`", "")

    for line in lines:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not all(set(c) <= {"-"} for c in cells):
                table.append(cells)
            continue
        flush_table()
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("!["):
            name = line[line.index("(") + 1:-1]
            mime = "image/gif" if name.endswith(".gif") else "image/png"
            data = base64.b64encode((folder / name).read_bytes()).decode()
            body.append(f'<img src="data:{mime};base64,{data}" style="max-width:100%">')
        elif line.startswith("- "):
            body.append(f"<li>{cell(line[2:])}</li>")
        elif line == "---":
            body.append("<hr>")
        elif line:
            body.append(f"<p>{cell(line)}</p>")
    flush_table()
    style = ("body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;font-size:90%}")
    return f"<!doctype html><html><head><meta charset='utf-8'><style>{style}</style></head><body>" + \
        "\n".join(body) + "</body></html>\n"


if __name__ == "__main__":
    sys.exit(main())
