"""The two-axis model against the population: resultant mean velocity, 95%
ellipse area and mean frequency of the model's AP and ML COP, computed the dataset's way, beside
BDSinfoCOP.txt's percentiles (87 young, 76 old subjects; per-subject median of the 3 eyes-open
firm trials), and the statokinesigram (ML against AP) beside a real person's trial.

    python -m pendulum_core study two-axes [--preset young_adult_2d] [--run runs/default_2d] [--seeds 10]
        [--trial BDS00001] [--out runs/studies/two-axes]

The classical controller uses the gains fitted with the model (the two-axis config's resolved
train.reference_*); --run adds a trained policy's runs (the policy it delivers)."""

from __future__ import annotations

import argparse
import json
import pathlib


from .. import _core
from ..analysis import plots
from ..analysis import population as two_axes
from ..analysis.data import load_hbedb_metadata, load_hbedb_trial
from ..experiments import protocol
from ..experiments.configs import load_config
from ..experiments.runs import policy_file, reference_controller
from ..model.params import make_params, params_from_dict
from ..paths import DATA, RUNS, study_config


def rows_md(name: str, comparisons: dict[str, two_axes.TwoAxisComparison]) -> list[str]:
    out = []
    first = next(iter(comparisons.values()))
    for i, row in enumerate(first.rows):
        cells = [f"{row.label} ({row.unit})"]
        for group, c in comparisons.items():
            r = c.rows[i]
            cells.append(f"{r.reference.p5:.3g}–{r.reference.p95:.3g} ({r.reference.p50:.3g})")
        r = first.rows[i]
        verdicts = " / ".join(("in" if c.rows[i].within else "out") for c in comparisons.values())
        cells.append(f"{r.model_median:.3g} ({r.model_min:.3g}–{r.model_max:.3g}); {verdicts}")
        out.append("| " + " | ".join(cells) + " |")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pendulum_core study two-axes", description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="young_adult_2d")
    ap.add_argument("--config", default=str(study_config("two_axes", "default_2d.json")),
                    help="where the classical gains come from (train.reference_*)")
    ap.add_argument("--run", default=None, help="a trained two-axis run directory")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--trial", default="BDS00001")
    ap.add_argument("--data", default=str(DATA))
    ap.add_argument("--out", default=str(RUNS / "studies" / "two-axes"))
    args = ap.parse_args(argv)

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = load_hbedb_metadata(pathlib.Path(args.data) / "hbedb" / "BDSinfoCOP.txt")
    p = make_params(preset=args.preset)
    controllers = {"classical": reference_controller(load_config(args.config), p)}
    if args.run:
        run = pathlib.Path(args.run)
        p = params_from_dict(json.loads((run / "config.json").read_text())["env"])
        controllers["learned"] = _core.load_mlp(str(policy_file(run)))
    trial = load_hbedb_trial(pathlib.Path(args.data) / "hbedb" / "trials" / f"{args.trial}.txt.gz", table)
    result, lines = {}, [f"# Two axes: {args.preset}, {args.seeds} runs of {args.seconds:g} s (after {protocol.T_SKIP_S:g} s "
                         f"dropped, {protocol.LOWPASS_HZ:g} Hz low-pass) per controller", ""]
    for name, policy in controllers.items():
        runs = protocol.simulate_analysed(p, policy, range(1, args.seeds + 1), args.seconds)
        fell = sum(r.terminated for r in runs)
        per_run = [protocol.two_axis_measures(r) for r in runs if not r.terminated]
        comps = {g: two_axes.compare_population(per_run, table, age_group=g) for g in ("Young", "Old")}
        result[name] = {"fell": fell, "ap_rms_mm": comps["Young"].ap_rms_mm, "ml_rms_mm": comps["Young"].ml_rms_mm,
                        "rows": {g: [r.__dict__ | {"reference": r.reference.__dict__} for r in c.rows]
                                 for g, c in comps.items()},
                        "per_run": comps["Young"].per_run}
        lines += [f"## {name} controller ({fell} of {args.seeds} runs fell)", "",
                  "| measure | young p5–p95 (p50), 87 subjects | old p5–p95 (p50), 76 subjects | "
                  "model median (min–max); within young / old |", "|---|---|---|---|",
                  *rows_md(name, comps), "",
                  f"AP RMS {comps['Young'].ap_rms_mm:.2f} mm, ML RMS {comps['Young'].ml_rms_mm:.2f} mm (medians).", ""]
        first = next(r for r in runs if not r.terminated)
        ap_mm, ml_mm = protocol.cop_mm(first, "ap"), protocol.cop_mm(first, "ml")
        fig = plots.statokinesigram(ap_mm, ml_mm, trial.ap_mm, trial.ml_mm,
                                    model_label=f"{args.preset}, {name}, seed 1",
                                    human_label=f"{trial.name} (subject {trial.subject}, eyes {trial.vision.lower()})")
        fig.savefig(out / f"statokinesigram_{name}.png", dpi=110)
        lines += [f"![statokinesigram](statokinesigram_{name}.png)", ""]
    (out / "two_axes.json").write_text(json.dumps(result, indent=2) + "\n")
    (out / "two_axes.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
