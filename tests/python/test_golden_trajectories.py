"""Simulations of the thesis model are bit-identical to those recorded before the model was
described in vector shapes (tools/record_golden.py wrote tests/fixtures/golden)."""

import json
import pathlib
import sys

import pytest

import pendulum_core as pc

ROOT = pathlib.Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "fixtures" / "golden"
sys.path.insert(0, str(ROOT / "tools"))
import record_golden  # noqa: E402


@pytest.mark.parametrize("case", ["pd_seed0", "pd_seed5", "actor_seed2000", "open_loop"])
def test_thesis_trajectories_are_bit_identical_to_the_recorded_ones(case):
    golden = json.loads((GOLDEN / "golden.json").read_text())["trajectories"][case]
    actor = pc.load_mlp(str(GOLDEN / "thesis_actor_last.txt"))
    tr = record_golden.trajectory_cases(pc, actor)[case]
    assert record_golden.column_hashes(tr) == golden
