"""The report end to end on a small run directory made here (no torch needed)."""

import json

import numpy as np

import pendulum_core as pc
from pendulum_core import report
from pendulum_core.runs import evaluate_policy, load_run


def make_run(tmp_path, gain=1.0):
    """A run directory as ./build/train writes it, with a linear 'actor' close to the PD reference."""
    p = pc.Params()
    pd = pc.pd_reference(p)
    weight = np.array([[-pd.kp, -pd.kd]]) / p.tau_max * gain
    actor = pc.Mlp([dict(weight=weight, bias=np.zeros(1), activation="identity")])
    run = tmp_path / "run"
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
    e = evaluate_policy(run.params, run.actor, seeds=range(3), duration=20)
    assert e.survived.all()
    assert abs(e.cost_vs_pd - 1.0) < 1e-9  # the same controller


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
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4 and "data:image/gif;base64," in html


def test_report_without_data_uses_the_builtin_table(tmp_path):
    run = make_run(tmp_path)
    assert report.main([str(run), "--seeds", "1", "--seconds", "20"]) == 0
    assert "built-in table" in (run / "report" / "report.md").read_text()


def test_report_errors_are_clear(tmp_path, capsys):
    assert report.main([str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_stability_curves_draws_every_run_against_the_pd_lines():
    import numpy as np
    from pendulum_core.plots import stability_curves

    steps = np.arange(1000, 6000, 1000)
    curves = {"seed 0": (steps, np.array([800.0, 0.5, 0.4, 0.4, 0.4])), "seed 1": (steps, np.full(5, 2.0))}
    fig = stability_curves(curves)
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert np.array_equal(lines["seed 0"].get_ydata(), curves["seed 0"][1])
    assert np.array_equal(lines["seed 1"].get_xdata(), steps)
    assert lines["3x PD (target)"].get_ydata()[0] == 3.0
