"""plots.py draws with the object API: it leaves matplotlib's backend alone and saves headless."""

import os
import subprocess
import sys
import textwrap

import numpy as np

import pendulum_core as pc
from pendulum_core.analysis import plots
from pendulum_core.analysis.reference import builtin_reference
from pendulum_core.experiments.protocol import model_sway


def test_importing_and_drawing_leaves_the_backend_and_pyplot_alone(tmp_path):
    # A fresh interpreter: the backend a user picked (here 'template', which needs no display)
    # survives importing plots and drawing and saving a figure, and pyplot is never imported.
    code = textwrap.dedent(f"""
        import sys, matplotlib
        matplotlib.use("template")
        before = matplotlib.get_backend()
        import pendulum_core.analysis.plots as plots
        assert matplotlib.get_backend() == before, (before, matplotlib.get_backend())
        fig = plots.learning_curves([], [], None)
        fig.savefig({str(tmp_path / "a.png")!r})
        assert matplotlib.get_backend() == before, (before, matplotlib.get_backend())
        assert "matplotlib.pyplot" not in sys.modules
        print("ok", before)
    """)
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok")
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_report_figure_saves_as_png(tmp_path):
    p = pc.Params()
    runs = [pc.simulate(p, policy=pc.pd_reference(p), duration=20, seed=s) for s in (0, 1)]
    ms = model_sway(runs)
    human = np.sin(np.linspace(0, 20, 2000))
    figures = {
        "sway": plots.sway_traces(runs[0], t_skip_s=5.0, human_cop_mm=human, human_com_mm=0.5 * human, human_label="test"),
        "psd": plots.psd_against_reference(ms.spectrum, builtin_reference(), pd=ms.spectrum),
        "torque": plots.torque_and_velocity(runs[0], t_skip_s=5.0),
        "learning": plots.learning_curves([{"step": 1, "return": -1.0}], [{"step": 1, "survival": 1.0,
                                                                           "mean_cost": 1e-4}], {"mean_cost": 1e-4}),
    }
    for name, fig in figures.items():
        path = tmp_path / f"{name}.png"
        fig.savefig(path, dpi=50)
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert path.stat().st_size > 1000, name
