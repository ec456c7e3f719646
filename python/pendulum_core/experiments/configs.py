"""Trainer config files read from Python: a config's model and its classical reference without
the trainer. The precedence is the trainer's (docs/training.md): the defaults, then the preset
(env.preset, with the controller gains fitted with it as train.reference_*), then the recipe (a
top-level "recipe": NAME from configs/recipes), then the config's own sections. The trainer's
--dump-config is the reference; a test holds every shipped config to it."""

from __future__ import annotations

import json
import os
import pathlib

from ..model.params import preset_controller
from ..paths import CONFIGS


def recipe_dirs() -> list[pathlib.Path]:
    """Where recipes are looked for: $PENDULUM_RECIPES, then configs/recipes (as the trainer does)."""
    dirs = [pathlib.Path(d) for d in os.environ.get("PENDULUM_RECIPES", "").split(os.pathsep) if d]
    return [d for d in [*dirs, CONFIGS / "recipes"] if d.is_dir()]


def load_recipe(name: str) -> dict:
    """Recipe NAME's sections (env, agent, train), without its description."""
    for d in recipe_dirs():
        path = d / f"{name}.json"
        if path.is_file():
            data = json.loads(path.read_text())
            return {k: v for k, v in data.items() if k != "description"}
    known = sorted({p.stem for d in recipe_dirs() for p in d.glob("*.json")})
    raise ValueError(f"unknown recipe '{name}' (recipes: {', '.join(known) or 'none found'})")


def resolve(config: dict) -> dict:
    """A config dict with its recipe and its preset's controller gains merged in; env keeps its
    "preset" key, which params_from_dict applies first."""
    config = json.loads(json.dumps(config))
    recipe = load_recipe(config.pop("recipe")) if "recipe" in config else {}
    out = {section: {**recipe.get(section, {}), **config.get(section, {})}
           for section in dict.fromkeys([*recipe, *config])}
    preset = out.get("env", {}).get("preset")
    if preset is not None:
        gains = {f"reference_{k}": v for k, v in preset_controller(preset).items()}
        out["train"] = {**gains, **out.get("train", {})}
    return out


def load_config(path) -> dict:
    """The config file at PATH, resolved as resolve() does."""
    path = pathlib.Path(path)
    try:
        return resolve(json.loads(path.read_text()))
    except OSError as e:
        raise ValueError(f"cannot read config {path}: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"config {path}: not valid JSON ({e})") from None
