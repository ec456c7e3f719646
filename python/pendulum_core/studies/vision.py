"""Eyes open and eyes closed: the model's Romberg quotients beside the data's.

Simulates the classical controller of the presets young_adult_eyes_open and _closed (or of a
joint fit's best config, --config BEST) under held-out seeds, measures both conditions as the
distance does, and compares the quotients of AP RMS, mean velocity and F50 with each subject's
(median and interquartile range over the young subjects of ../shared/data).

With the seed sweeps configs/studies/vision/sweeps/eyes_{open,closed}_seeds.json done
(python -m pendulum_core sweep FILE),
it adds the learned controller: each training seed's eyes-closed policy against the same seed's
eyes-open one.

The table's runs (--runs from --seed-start, 1000 from 300001) are ones that no fit or scan used.
With --senses CONFIG (default configs/studies/vision/senses_2d.json, the senses fitted to the
population table's four conditions), it adds that two-axis model in each condition of eyes and
surface against the table's young adults, and the eyes-closed/open quotients on each surface.

--weight-scan W,W,... adds a scan of the eyes-closed weight (the presets' is fitted): the quotients with
eyes_closed_weight_omega at each W, on --sets sets of --scan-runs runs from --scan-seed-start.

Usage: python -m pendulum_core study vision [--config CONFIG] [--out runs/studies/vision]
       python -m pendulum_core study vision --weight-scan 1,0.9,0.82,0.7 --sets 10   (a scan around the fitted weight)
Writes OUT/report.md, OUT/romberg.json, OUT/romberg.png, OUT/conditions.png (and OUT/romberg_learned.png)."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from ..analysis import distance as dist
from ..analysis import plots, population, romberg
from ..analysis.reference import MEASURES
from ..experiments import protocol
from ..experiments.configs import load_config
from ..experiments.runs import load_run, reference_controller
from ..experiments.sweep import done_point_dirs
from ..model.params import params_from_dict
from ..paths import DATA, RUNS, display_path, study_config



def model_profile(cfg: dict, *, eyes_closed: bool, seeds, seconds: float) -> dist.SwayProfile:
    env = {**cfg["env"], "eyes_closed": eyes_closed}
    params = params_from_dict(env)
    policy = reference_controller({**cfg, "env": env}, params)
    runs = protocol.simulate_analysed(params, policy, seeds, seconds)
    fell = [s for s, t in zip(seeds, runs) if t.terminated]
    if fell:
        raise SystemExit(f"error: the model fell with the eyes {'closed' if eyes_closed else 'open'} (seeds {fell})")
    return protocol.median_profile(runs)


def sets_within(quotients: list[dict[str, float]], data: romberg.RombergData) -> int:
    """How many sets' quotients lie within people's IQR on every measure."""
    return sum(all(romberg.compare(q, data).within_iqr.values()) for q in quotients)


def weight_scan(cfg: dict, data: romberg.RombergData, weights, *, sets: int, runs: int, start: int,
                seconds: float) -> dict[float, list[dict[str, float]]]:
    """The classical model's quotients with eyes_closed_weight_omega at each of `weights`, on
    `sets` disjoint sets of `runs` seeds each, from `start`: weight -> one quotient dict per set."""
    blocks = [range(start + k * runs, start + (k + 1) * runs) for k in range(sets)]
    opened = [model_profile(cfg, eyes_closed=False, seeds=b, seconds=seconds) for b in blocks]
    out = {}
    for w in weights:
        env = {**cfg["env"], "eyes_closed_weight_omega": w}
        out[w] = [romberg.model_romberg(o, model_profile({**cfg, "env": env}, eyes_closed=True, seeds=b,
                                                        seconds=seconds)) for b, o in zip(blocks, opened)]
        print(f"[vision] weight {w:g}: within the IQR in {sets_within(out[w], data)} of {sets} sets", file=sys.stderr,
              flush=True)
    return out


def scan_lines(scan: dict[float, list[dict[str, float]]], data: romberg.RombergData, *, runs: int,
               start: int) -> list[str]:
    sets = len(next(iter(scan.values())))
    lines = ["## Eyes-closed weight of the seen angular velocity", "",
             f"Classical controller; each cell is one set of {runs} runs, seeds from {start} "
             "(RMS / velocity / F50 quotients). People's IQR: " +
             ", ".join(f"{MEASURES[m][0]} {data.q25[m]:.2f}-{data.q75[m]:.2f}" for m in romberg.ROMBERG_MEASURES) +
             ".", "", "| eyes_closed_weight_omega | " + " | ".join(f"set {k + 1}" for k in range(sets)) +
             " | sets within the IQR on all three |", "|---|" + "---|" * (sets + 1)]
    for w, quotients in scan.items():
        lines.append(f"| {w:g} | " + " | ".join(" / ".join(f"{q[m]:.2f}" for m in romberg.ROMBERG_MEASURES)
                                                for q in quotients) + f" | {sets_within(quotients, data)} of {sets} |")
    return lines + [""]


def learned_profiles(sweep_dir: pathlib.Path, *, seeds, seconds: float) -> dict[int, dist.SwayProfile | None]:
    """Each trained seed's final actor on its own model: the median profile (None if a run fell)."""
    out = {}
    for point in done_point_dirs(sweep_dir):
        run = load_run(point)
        runs = protocol.simulate_analysed(run.params, run.actor, seeds, seconds)
        out[int(run.config["train"]["seed"])] = (None if any(t.terminated for t in runs) else
                                                 protocol.median_profile(runs))
        print(f"[vision] learned: {point.name} simulated", file=sys.stderr, flush=True)
    return out


CONDITIONS = (("Open", "Firm"), ("Closed", "Firm"), ("Open", "Foam"), ("Closed", "Foam"))


def condition_label(vision: str, surface: str) -> str:
    return f"eyes {vision.lower()}, {surface.lower()}"


def senses_comparisons(cfg: dict, table, *, seeds, seconds: float) -> dict[str, population.TwoAxisComparison]:
    """The two-axis model of `cfg` (its classical gains) in each of CONDITIONS, measured the
    dataset's way, against the young group of the population table in the same condition."""
    from ..experiments.fit import condition_env

    out = {}
    for vision, surface in CONDITIONS:
        env = {**cfg["env"], **condition_env(vision, surface)}
        params = params_from_dict(env)
        runs = protocol.simulate_analysed(params, reference_controller({**cfg, "env": env}, params), seeds, seconds)
        fell = [s for s, t in zip(seeds, runs) if t.terminated]
        if fell:
            raise SystemExit(f"error: the model fell, {condition_label(vision, surface)} (seeds {fell})")
        out[condition_label(vision, surface)] = population.compare_population(
            [protocol.two_axis_measures(t) for t in runs], table, age_group="Young", vision=vision, surface=surface)
    return out


def senses_lines(config: str, comparisons: dict[str, population.TwoAxisComparison], quotients, *, seeds) -> list[str]:
    """The four conditions' table and the eyes-closed/open quotients on each surface."""
    lines = ["## Four conditions: eyes and surface", "",
             f"{config}: the two-axis model with the classical controller, {len(seeds)} runs per condition (seeds "
             f"{seeds.start}-{seeds.stop - 1}), measured the dataset's way; people: the population table's young "
             "adults, each subject's median over their trials (p5-p95, median in brackets).", "",
             "| condition | " + " | ".join(f"{r.label} ({r.unit}): people | model"
                                           for r in next(iter(comparisons.values())).rows) + " |",
             "|---|" + "---|---|" * len(population.TWO_AXIS_MEASURES)]
    for label, c in comparisons.items():
        lines.append(f"| {label} | " + " | ".join(
            f"{r.reference.p5:.3g}-{r.reference.p95:.3g} ({r.reference.p50:.3g}) | "
            f"{r.model_median:.3g} ({'in' if r.within else 'out'})" for r in c.rows) + " |")
    lines += ["", "Eyes closed / eyes open (people: median and IQR of each subject's quotient):", "",
              "| surface | " + " | ".join(MEASURES[m][0] + ": people | model" for m in population.TWO_AXIS_MEASURES)
              + " |", "|---|" + "---|---|" * len(population.TWO_AXIS_MEASURES)]
    for surface, q in quotients.items():
        model = {r.name: (comparisons[condition_label("Closed", surface)].rows[i].model_median / r.model_median)
                 for i, r in enumerate(comparisons[condition_label("Open", surface)].rows)}
        lines.append(f"| {surface.lower()} ({q.subjects} subjects) | " + " | ".join(
            f"{q.median[m]:.2f} ({q.q25[m]:.2f}-{q.q75[m]:.2f}) | {model[m]:.2f}" for m in population.TWO_AXIS_MEASURES)
            + " |")
    return lines + ["", "![four conditions](conditions.png)", ""]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study vision", description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(study_config("vision", "eyes_open.json")),
                    help="a trainer config of the eyes-open model with its classical gains (a joint fit's "
                         "best_config.json works too)")
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--out", default=str(RUNS / "studies" / "vision"))
    ap.add_argument("--runs", type=int, default=1000,
                    help="model runs per condition; F50 moves in 1/60 Hz bins, and the median of few runs is noisy")
    ap.add_argument("--seed-start", type=int, default=300001,
                    help="the runs' first seed (300001..: seeds that no fit or scan used)")
    ap.add_argument("--sweeps", default=str(RUNS / "sweeps"),
                    help="where eyes_open_seeds/ and eyes_closed_seeds/ are (the learned controllers)")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--senses", default=str(study_config("vision", "senses_2d.json")),
                    help="a two-axis trainer config with foam's noise, run in the four conditions of eyes and "
                         "surface against the population table ('' skips it)")
    ap.add_argument("--senses-runs", type=int, default=300, help="two-axis runs per condition of --senses")
    ap.add_argument("--weight-scan", metavar="W,W,...",
                    help="also scan eyes_closed_weight_omega over these values, in (0, 1]")
    ap.add_argument("--sets", type=int, help="the scan's disjoint seed sets (default 10)")
    ap.add_argument("--scan-runs", type=int, help="runs per condition in each set of the scan (default 200)")
    ap.add_argument("--scan-seed-start", type=int, help="the scan's first seed (default 10001)")
    args = ap.parse_args(argv)
    scan_options = {"--sets": args.sets, "--scan-runs": args.scan_runs, "--scan-seed-start": args.scan_seed_start}
    if not args.weight_scan and any(v is not None for v in scan_options.values()):
        ap.error(f"{', '.join(k for k, v in scan_options.items() if v is not None)}: only with --weight-scan")
    sets, scan_runs = args.sets or 10, args.scan_runs or 200
    scan_start = 10001 if args.scan_seed_start is None else args.scan_seed_start
    try:
        scan = [float(w) for w in args.weight_scan.split(",")] if args.weight_scan else []
    except ValueError:
        ap.error(f"--weight-scan {args.weight_scan!r}: expected numbers separated by commas")
    if any(not 0 < w <= 1 for w in scan):
        ap.error(f"--weight-scan {args.weight_scan!r}: each eyes_closed_weight_omega must be in (0, 1]")
    if args.runs < 1 or sets < 1 or scan_runs < 1 or args.senses_runs < 1:
        ap.error("--runs, --senses-runs, --sets and --scan-runs must be at least 1")
    cfg = load_config(args.config)
    senses_cfg = load_config(args.senses) if args.senses else None  # a bad file fails before any run
    seeds = range(args.seed_start, args.seed_start + args.runs)
    print(f"[vision] {args.config}: {args.runs} runs of {args.seconds:g} s per condition", file=sys.stderr)
    profiles = {closed: model_profile(cfg, eyes_closed=closed, seeds=seeds, seconds=args.seconds)
                for closed in (False, True)}
    data = romberg.subject_romberg(args.data)
    comparison = romberg.compare(romberg.model_romberg(profiles[False], profiles[True]), data)
    targets = {v: dist.group_target(args.data, vision=v) for v in ("Open", "Closed")}
    scanned = weight_scan(cfg, data, scan, sets=sets, runs=scan_runs, start=scan_start,
                          seconds=args.seconds) if scan else {}
    senses = {}
    if args.senses:
        from ..analysis.data import load_hbedb_metadata

        table = load_hbedb_metadata(pathlib.Path(args.data) / "hbedb" / "BDSinfoCOP.txt")
        senses_seeds = range(args.seed_start, args.seed_start + args.senses_runs)
        print(f"[vision] {args.senses}: {args.senses_runs} two-axis runs in each of {len(CONDITIONS)} conditions",
              file=sys.stderr, flush=True)
        senses = senses_comparisons(senses_cfg, table, seeds=senses_seeds, seconds=args.seconds)
        surface_q = {s: population.surface_quotients(table, "Young", s) for s in ("Firm", "Foam")}
    learned = {v: learned_profiles(pathlib.Path(args.sweeps) / f"eyes_{v}_seeds", seeds=seeds, seconds=args.seconds)
               for v in ("open", "closed")}

    # Everything is measured: only now is anything written.
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plots.romberg_quotients(comparison).savefig(out / "romberg.png", dpi=120)
    lines = [f"# Eyes open and eyes closed: {args.config}", "",
             f"Classical controller, {args.runs} runs of {args.seconds:g} s per condition (seeds {seeds.start}-"
             f"{seeds.stop - 1}), medians; people: the young subjects {', '.join(map(str, data.subjects))} of "
             "HBEDB, firm surface, each subject's median of 3 trials per condition.", "",
             "| measure | model open | model closed | people open | people closed | model quotient | "
             "people's quotient: median (IQR) | same direction | within IQR |", "|---|---|---|---|---|---|---|---|---|"]
    for m, q in comparison.model.items():
        label, unit = MEASURES[m][0], MEASURES[m][1]
        lines.append(f"| {label} ({unit}) | {profiles[False].values[m]:.3g} | {profiles[True].values[m]:.3g} | "
                     f"{targets['Open'].profile.values[m]:.3g} | {targets['Closed'].profile.values[m]:.3g} | {q:.2f} | "
                     f"{data.median[m]:.2f} ({data.q25[m]:.2f}-{data.q75[m]:.2f}) | "
                     f"{'yes' if comparison.same_direction[m] else 'no'} | {'yes' if comparison.within_iqr[m] else 'no'} |")
    lines += ["", "![Romberg quotients](romberg.png)", ""]
    if scanned:
        lines += scan_lines(scanned, data, runs=scan_runs, start=scan_start)
    if senses:
        plots.conditions_against_population(senses).savefig(out / "conditions.png", dpi=120)
        lines += senses_lines(display_path(args.senses), senses, surface_q, seeds=senses_seeds)
    pairs = {s: (learned["open"][s], learned["closed"][s]) for s in sorted(set(learned["open"]) & set(learned["closed"]))}
    learned_summary = {}
    if pairs:
        stood = {s: romberg.model_romberg(*p) for s, p in pairs.items() if None not in p}
        lines += ["## Learned controller", "",
                  f"Each training seed's policy trained with the eyes closed against the same seed's trained with them "
                  f"open (configs/studies/vision/sweeps/eyes_{{open,closed}}_seeds.json), the same runs as above. Seeds where both "
                  f"stood: {len(stood)} of {len(pairs)}.", "",
                  "| measure | " + " | ".join(f"seed {s}" for s in stood) + " | median | people: median (IQR) | "
                  "median within IQR |", "|---|" + "---|" * (len(stood) + 3)]
        for m in romberg.ROMBERG_MEASURES:
            qs = [stood[s][m] for s in stood]
            med = float(np.median(qs)) if qs else float("nan")
            learned_summary[m] = {"per_seed": {str(s): stood[s][m] for s in stood}, "median": med}
            lines.append(f"| {MEASURES[m][0]} | " + " | ".join(f"{q:.2f}" for q in qs) + f" | {med:.2f} | "
                         f"{data.median[m]:.2f} ({data.q25[m]:.2f}-{data.q75[m]:.2f}) | "
                         f"{'yes' if data.q25[m] <= med <= data.q75[m] else 'no'} |")
        if stood:
            median_q = {m: learned_summary[m]["median"] for m in romberg.ROMBERG_MEASURES}
            plots.romberg_quotients(romberg.compare(median_q, data)).savefig(out / "romberg_learned.png", dpi=120)
            lines += ["", "![learned](romberg_learned.png)", ""]
    (out / "report.md").write_text("\n".join(lines))
    (out / "romberg.json").write_text(json.dumps({
        "config": args.config, "seeds": list(seeds), "model": comparison.model,
        "model_values": {("closed" if k else "open"): p.values for k, p in profiles.items()},
        "people": {"subjects": list(data.subjects), "median": data.median, "q25": data.q25, "q75": data.q75,
                   "per_subject": {m: r.tolist() for m, r in data.ratios.items()}},
        "same_direction": comparison.same_direction, "within_iqr": comparison.within_iqr,
        "learned": learned_summary,
        "conditions": {label: {"within": {r.name: r.within for r in c.rows},
                               "model": {r.name: r.model_median for r in c.rows},
                               "people": {r.name: [r.reference.p5, r.reference.p50, r.reference.p95] for r in c.rows}}
                       for label, c in senses.items()} if senses else None,
        "weight_scan": {"runs": scan_runs, "seed_start": scan_start,
                        "quotients": {f"{w:g}": q for w, q in scanned.items()}} if scanned else None},
        indent=2) + "\n")
    print("\n".join(lines[4:]))
    print(f"[vision] wrote {out}/report.md, romberg.json, romberg.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
