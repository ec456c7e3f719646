"""The studies: each a module with main(argv), run as `python -m pendulum_core study NAME`, its
results written under runs/studies/NAME and described in docs/results/NAME.md."""

from __future__ import annotations

import importlib

# Study name -> (module, what it shows).
STUDIES: dict[str, tuple[str, str]] = {
    "default": ("default_fit", "the fitted default against people, seed by seed, beside the thesis configuration"),
    "vision": ("vision", "eyes open and eyes closed: the model's Romberg quotients beside people's"),
    "parkinson": ("parkinson", "Parkinson's presets against the older-adult baseline and the published directions"),
    "two-axes": ("two_axes", "the two-axis model against the population table, and its statokinesigram"),
    "two-axes-fit": ("ml_axis", "fit the ML axis of the two-axis model to a group's ML COP"),
    "subjects": ("subjects", "fit every subject of the reference data and tabulate the fits"),
    "validation": ("validation", "fits predicting trials (and subjects) they did not see, beside the data's own floor"),
    "profiles": ("profiles", "each fitted parameter's profile of the distance: what the data identify"),
    "context-policy": ("context_policy", "a context policy against controllers trained for each point"),
    "seeds": ("seeds", "whether training seeds agree: stood, cost over the floor, the spreads of the sway measures"),
    "floors": ("floors", "each controller's cost over the optimum of its own objective (LQG, best linear, PD, learned)"),
}


def main(name: str, argv: list[str]) -> int:
    """Run study NAME with its own command-line arguments."""
    module, _ = STUDIES[name]
    return importlib.import_module(f"{__name__}.{module}").main(argv)
