"""The report end to end on a small run directory made here (no torch needed)."""

import base64
import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest

import pendulum_core as pc
from pendulum_core.experiments import report
from pendulum_core.analysis.data import load_com_trajectory, load_hbedb_metadata
from pendulum_core.analysis.reference import MEASURES, builtin_reference, reference_ranges
from pendulum_core.experiments import protocol
from pendulum_core.experiments.runs import load_run


def make_run(tmp_path, gain=1.0, name="run", **env):
    """A run directory as ./build/train writes it, with a linear 'actor' close to the PD reference;
    `env` sets model parameters in its config."""
    p = pc.make_params(**env)
    pd = pc.pd_reference(p)
    weight = np.array([[-pd.kp, -pd.kd]]) / p.tau_max * gain
    actor = pc.Mlp([dict(weight=weight, bias=np.zeros(1), activation="identity")])
    run = tmp_path / name
    run.mkdir()
    pc.save_mlp(str(run / "actor_last.txt"), actor)
    pc.save_mlp(str(run / "actor_best.txt"), actor)
    (run / "config.json").write_text(json.dumps({"env": pc.params_to_dict(p), "agent": {}, "train": {}}))
    log = [{"type": "reference", "mean_cost": 4.7e-5, "survival": 1.0},
           {"type": "episode", "step": 1000, "episode": 1, "return": -0.5, "length": 1000, "terminated": False},
           {"type": "eval", "step": 1000, "survival": 1.0, "mean_cost": 5e-5, "cost_vs_pd": 1.06}]
    (run / "log.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    return run


def test_load_run_and_evaluate_against_pd(tmp_path):
    run = load_run(make_run(tmp_path))
    assert run.reference["mean_cost"] == 4.7e-5 and len(run.evals) == 1 and len(run.episodes) == 1
    e = protocol.evaluate(run.params, run.actor, protocol.Protocol(runs=3, seconds=20, seed0=0))
    assert e.survived.all() and len(e.trajectories) == 3 and [t.duration for t in e.trajectories] == [20.0] * 3
    assert abs(e.cost_vs_reference - 1.0) < 1e-9  # the same controller


def test_a_run_delivers_the_policy_its_config_names(tmp_path):
    """train.deliver picks actor_best.txt or actor_last.txt for every reader; an explicit actor
    wins; a run whose delivered file is missing is an error naming it."""
    from pendulum_core.experiments.runs import policy_file

    run_dir = make_run(tmp_path)
    best = pc.Mlp([dict(weight=np.array([[-3.0, -1.0]]), bias=np.zeros(1), activation="identity")])
    pc.save_mlp(str(run_dir / "actor_best.txt"), best)
    assert load_run(run_dir).actor_file.name == "actor_last.txt"  # no train.deliver: the trainer's default
    config = json.loads((run_dir / "config.json").read_text())
    config["train"]["deliver"] = "best"
    (run_dir / "config.json").write_text(json.dumps(config))
    run = load_run(run_dir)
    assert run.actor_file == policy_file(run_dir) == run_dir / "actor_best.txt"
    x = [0.01, -0.02]
    assert run.actor.forward(np.array(x)) == pytest.approx(best.forward(np.array(x)))
    assert load_run(run_dir, "last").actor_file.name == "actor_last.txt"
    (run_dir / "actor_best.txt").unlink()
    with pytest.raises(FileNotFoundError, match="actor_best.txt"):
        load_run(run_dir)


def test_report_writes_figures_table_and_page(tmp_path, shared_data):
    run = make_run(tmp_path)
    out = tmp_path / "out"
    assert report.main([str(run), "--data", str(shared_data), "--out", str(out), "--seeds", "2",
                        "--seconds", "30"]) == 0
    for name in ("sway.png", "psd.png", "torque_velocity.png", "learning.png", "animation.gif",
                 "report.md", "report.html"):
        assert (out / name).is_file() and (out / name).stat().st_size > 1000, name
    md = (out / "report.md").read_text()
    assert "| AP RMS | mm |" in md and "within 5-95%?" in md and "Santos" in md
    assert "best static linear policy" not in md  # the thesis's objective has no torque cost: no floor
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4 and "data:image/gif;base64," in html
    page = Page(html)
    # the measures table: a header row and one row per measure, cells as written in report.md
    measures = next(t for t in page.tables if t[0][:4] == ["measure", "unit", "learned controller", "classical controller"])
    assert len(measures) == 1 + len(MEASURES)
    assert ["AP RMS", "mm"] == measures[1][:2] and measures[1][-1] in ("yes", "no")
    # images: every one embedded, none left pointing at a file, each the bytes of the file written
    assert set(page.images) == {"sway.png", "psd.png", "torque_velocity.png", "learning.png", "animation.gif"}
    for alt, src in page.images.items():
        mime, data = re.fullmatch(r"data:(image/\w+);base64,(.+)", src).groups()
        assert mime == ("image/gif" if alt.endswith(".gif") else "image/png")
        assert base64.b64decode(data) == (out / alt).read_bytes(), alt
    # the parameters table: every field the core has, by name
    params = next(t for t in page.tables if t[0] == ["parameter", "value", "default", "description"])
    assert [r[0] for r in params[1:]] == pc.param_names()
    # the recorded person's COM is measured, not quoted
    person = np.std(load_com_trajectory(shared_data / "com" / "postureData.txt.gz").ap_mm)
    assert f"sways {person:.2f} mm RMS AP" in md


class Page(HTMLParser):
    """Tables (lists of rows of cell text) and images (alt -> src, alt named after the file) of a page."""

    def __init__(self, html):
        super().__init__()
        self.tables, self.images, self._cell = [], {}, None
        self.feed(html)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell = ""
        elif tag == "img":
            name = {"animation": "animation.gif"}.get(a["alt"], a["alt"] + ".png")
            self.images[name] = a["src"]

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1][-1].append(self._cell.strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def test_report_gives_the_cost_over_the_best_static_linear_policy(tmp_path):
    from pendulum_core.model import linear
    from pendulum_core.model.linear import best_static_policy

    run = make_run(tmp_path, w_tau=0.1, sensory_delay=0.1, muscle_time_constant=0.05)
    out = tmp_path / "out"
    assert report.main([str(run), "--out", str(out), "--seeds", "2", "--seconds", "20"]) == 0
    md = (out / "report.md").read_text()
    p = load_run(run).params
    floor = best_static_policy(p, steps=2000).cost  # over runs of 20 s, as the report's
    ev = protocol.evaluate(p, load_run(run).actor, protocol.Protocol(runs=2, seconds=20.0))
    assert f"{ev.mean_cost / floor:.2f}x the best static linear policy" in md
    assert f"{floor:.3g} on the linearised model over these runs" in md and ev.mean_cost > floor
    # The four controllers side by side: the floors' own runs are simulated and measured too.
    assert ("| measure | unit | learned controller | classical controller | best static linear policy | LQG | p5 |"
            in md)
    runs = [pc.simulate(p, policy=pc.LinearController(**vars(linear.lqg(linear.linearise(p),
                        initial=linear.reset_covariance(p)).controller)), duration=20.0, seed=s)
            for s in protocol.Protocol(runs=2, seconds=20.0).seeds]
    lqg_cost = np.mean(np.concatenate([-t.reward for t in runs]))
    assert f"The LQG of the linearised model, simulated on the model: {lqg_cost:.3g}" in md


def test_report_describes_the_runs_own_model(tmp_path):
    run = make_run(tmp_path, filter_factor=0.35)
    assert report.main([str(run), "--seeds", "1", "--seconds", "20", "--no-animation"]) == 0
    md = (run / "report" / "report.md").read_text()
    desc = dict(pc._core.param_fields())["filter_factor"]
    assert f"`filter_factor` = 0.35 (default 0.83: {report.md_text(desc)})" in md
    assert "| `filter_factor` | **0.35** | 0.83 |" in md
    assert "1 of " in md and "thesis" not in md.lower() and "sqrt(40)" not in md
    default = make_run(tmp_path, name="default")
    assert report.main([str(default), "--seeds", "1", "--seconds", "20", "--no-animation"]) == 0
    md = (default / "report" / "report.md").read_text()
    assert "parameters at their defaults" in md and "thesis" not in md.lower() and "**" not in md.split(
        "## Model parameters")[1].split("##")[0]


def test_report_for_another_group_uses_it_throughout(tmp_path, shared_data):
    run = make_run(tmp_path)
    out = tmp_path / "out"
    assert report.main([str(run), "--data", str(shared_data), "--out", str(out), "--seeds", "1", "--seconds", "20", "--no-animation",
                        "--age-group", "Old", "--vision", "Closed"]) == 0
    md = (out / "report.md").read_text()
    assert "old adults, eyes closed, firm surface" in md and "young" not in md.lower()
    r = reference_ranges(shared_data, "Old", "Closed").ranges["resultant_velocity_mm_s"]
    row = next(line for line in md.splitlines() if line.startswith("| resultant mean velocity"))
    assert [c.strip() for c in row.strip("|").split("|")][4:7] == [report.fmt(r.p5), report.fmt(r.p50),
                                                                   report.fmt(r.p95)]
    # the real trace shown is a trial of that group
    name = re.search(r"against a real person \(HBEDB (BDS\d+), subject (\d+)", md).group(1)
    table = load_hbedb_metadata(shared_data / "hbedb" / "trials.csv")
    row = table.row(name)
    assert (row["age_group"], row["vision"], row["surface"]) == ("Old", "Closed", "Firm")


def test_report_for_another_group_from_the_builtin_table(tmp_path):
    run = make_run(tmp_path)
    assert report.main([str(run), "--seeds", "1", "--seconds", "20", "--no-animation", "--age-group", "Old", "--vision", "Closed"]) == 0
    md = (run / "report" / "report.md").read_text()
    ref = builtin_reference("Old", "Closed")
    row = next(line for line in md.splitlines() if line.startswith("| resultant mean velocity"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    r = ref.ranges["resultant_velocity_mm_s"]
    assert cells[4:7] == [report.fmt(r.p5), report.fmt(r.p50), report.fmt(r.p95)]
    assert "old adults, eyes closed" in md and "young" not in md.lower()


def test_report_refuses_a_group_the_builtin_table_lacks(tmp_path, capsys):
    run = make_run(tmp_path)
    assert report.main([str(run), "--surface", "Foam"]) == 2
    assert "no built-in reference" in capsys.readouterr().err


def test_report_without_data_uses_the_builtin_table(tmp_path):
    run = make_run(tmp_path)
    assert report.main([str(run), "--seeds", "1", "--seconds", "20", "--no-animation"]) == 0
    page = (run / "report" / "report.md").read_text()
    assert "built-in table" in page
    # --no-animation: no GIF, and the page does not point at one.
    assert not (run / "report" / "animation.gif").exists() and "animation.gif" not in page


def test_report_errors_are_clear(tmp_path, capsys):
    assert report.main([str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_stability_curves_draws_every_run_against_the_pd_lines():
    import numpy as np
    from pendulum_core.analysis.plots import stability_curves

    steps = np.arange(1000, 6000, 1000)
    curves = {"seed 0": (steps, np.array([800.0, 0.5, 0.4, 0.4, 0.4])), "seed 1": (steps, np.full(5, 2.0))}
    fig = stability_curves(curves)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert np.array_equal(lines["seed 0"].get_ydata(), curves["seed 0"][1])
    assert np.array_equal(lines["seed 1"].get_xdata(), steps)
    assert lines["3x PD (target)"].get_ydata()[0] == 3.0


def test_a_model_without_floors_still_gets_its_report(tmp_path, monkeypatch):
    from pendulum_core.model import linear

    def refuse(*args, **kwargs):
        raise ValueError("best_static_policy: no starting PD stabilises the linear model")

    monkeypatch.setattr(linear, "best_static_policy", refuse)
    run = make_run(tmp_path, w_tau=0.1)
    out = tmp_path / "out"
    assert report.main([str(run), "--out", str(out), "--seeds", "1", "--seconds", "20", "--no-animation"]) == 0
    md = (out / "report.md").read_text()
    # The LQG column stands on its own; the static floor and its ratio are left out.
    assert "| measure | unit | learned controller | classical controller | LQG | p5 |" in md
    assert "best static linear policy" not in md
