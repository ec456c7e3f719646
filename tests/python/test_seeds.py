"""study seeds: a sweep's seeds against the bars, from its summary.csv, checked against numpy on a
summary written here (seeds that fell, a seed out of the range asked, a sweep where none stood)."""

import csv

import numpy as np
import pytest

from pendulum_core.studies import seeds

COLUMNS = ["id", "train.seed", "status", "survival", "cost_vs_best_linear", "ap_rms_mm", "ap_mean_velocity_mm_s", "ap_f50_hz",
           "ap_f95_hz", "n_within", "n_measures"]


def write_summary(path, rows, columns=COLUMNS):
    path.mkdir(parents=True, exist_ok=True)
    with open(path / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)
    return path


def row(seed, survival, ratio, rms, velocity, f50, f95, within):
    return {"id": f"seed={seed}", "train.seed": seed, "status": "ok", "survival": survival, "cost_vs_best_linear": ratio,
            "ap_rms_mm": rms, "ap_mean_velocity_mm_s": velocity, "ap_f50_hz": f50, "ap_f95_hz": f95,
            "n_within": within, "n_measures": 11}


ROWS = [row(0, 1.0, 1.1, 4.0, 5.0, 0.2, 1.0, 9), row(1, 1.0, 1.9, 6.0, 5.5, 0.1, 0.5, 7),
        row(2, 0.8, 40.0, float("nan"), float("nan"), float("nan"), float("nan"), 0),  # fell in a run
        row(3, 1.0, 1.25, 5.0, 11.0, 0.4, 0.8, 5), row(12, 1.0, 300.0, 100.0, 400.0, 1.0, 1.1, 0)]


def test_the_agreement_of_a_sweep_matches_numpy(tmp_path):
    folder = write_summary(tmp_path / "sweep", ROWS)
    [a] = seeds.agreements(folder / "summary.csv", "x", (0, 9))
    assert list(a.seeds) == [0, 1, 2, 3]  # seed 12 is outside 0-9
    assert list(a.stood) == [True, True, False, True]
    ratios = np.array([1.1, 1.9, 40.0, 1.25])
    np.testing.assert_allclose(a.cost_ratio, ratios)
    stood = {"ap_rms_mm": [4.0, 6.0, 5.0], "ap_mean_velocity_mm_s": [5.0, 5.5, 11.0], "ap_f50_hz": [0.2, 0.1, 0.4],
             "ap_f95_hz": [1.0, 0.5, 0.8]}
    for m, v in stood.items():
        assert a.spread[m] == pytest.approx(max(v) / min(v))
    assert (a.within, a.measured) == (21, 44)
    line = seeds.markdown_row(a)
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:6] == ["x", "3/4", f"{np.median(ratios):.3g}", "2", "3", "40"]  # 1.25 counts as within 1.25x
    assert cells[6] == "1.5 / 2.2 / 4.0 / 2.0"


def test_the_command_writes_a_table_and_names_the_bad_folder(tmp_path, capsys):
    good = write_summary(tmp_path / "good", ROWS)
    fallen = write_summary(tmp_path / "fallen", [{"id": "seed=0", "train.seed": 0, "status": "ok", "survival": 0.0,
                                                 "cost_vs_best_linear": 500.0}],
                           ["id", "train.seed", "status", "survival", "cost_vs_best_linear"])
    out = tmp_path / "out"
    assert seeds.main([f"mine={good}", str(fallen), "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    assert "| mine | 4/5 |" in text and "| fallen | 0/1 |" in text and "nan / nan / nan / nan" in text
    assert seeds.main([str(tmp_path / "missing"), "--out", str(out)]) == 2
    assert "missing: no summary.csv" in capsys.readouterr().err
    assert seeds.main([str(good), "--seeds", "a-b", "--out", str(out)]) == 2
    assert "--seeds" in capsys.readouterr().err


def test_a_list_sweep_crossed_with_seeds_gives_one_row_per_setting(tmp_path):
    columns = ["id", "agent.gamma", "train.seed", "status", *COLUMNS[3:]]
    rows = [{**row(s, 1.0, r, 5.0, 6.0, 0.2, 1.0, 8), "agent.gamma": g}
            for g, ratios in ((0.98, (2.0, 4.0)), (0.995, (1.0, 1.2))) for s, r in zip((0, 1), ratios)]
    folder = write_summary(tmp_path / "list", rows, columns)
    found = seeds.agreements(folder / "summary.csv", "changes")
    assert [a.label for a in found] == ["changes: agent.gamma 0.98", "changes: agent.gamma 0.995"]
    assert [float(np.median(a.cost_ratio)) for a in found] == [3.0, 1.1]
