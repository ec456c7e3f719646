"""Where the repository's folders are: the configs, the trainer's build tree, the runs, and the
reference data beside the project. The package is installed editable from the checkout, so these
are found from this file's place in it."""

from __future__ import annotations

import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]  # the checkout: python/pendulum_core/paths.py
CONFIGS = ROOT / "configs"
RUNS = ROOT / "runs"
BUILD = ROOT / "build"
DOCS = ROOT / "docs"
# The recordings of people standing (force-plate COP, one COM trajectory); $PENDULUM_DATA overrides.
DATA = pathlib.Path(os.environ.get("PENDULUM_DATA", ROOT.parent / "shared" / "data"))


def study_config(study: str, name: str) -> pathlib.Path:
    """configs/studies/STUDY/NAME: a study's own config or sweep file."""
    return CONFIGS / "studies" / study / name


def display_path(path) -> str:
    """PATH as a report names it: relative to the checkout where it lies inside it, else as given."""
    p = pathlib.Path(path)
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)
