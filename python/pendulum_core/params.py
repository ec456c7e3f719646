"""Model parameters by name: the field list comes from the C++ core (Params), so the JSON
configs, the bindings and keyword arguments all use the same names."""

from __future__ import annotations

import difflib
from typing import Any, Mapping

from . import _core

_FIELDS: dict[str, str] = dict(_core.param_fields())


def param_names() -> list[str]:
    """Every Params field, in declaration order."""
    return list(_FIELDS)


def _unknown(key: str) -> ValueError:
    close = difflib.get_close_matches(key, _FIELDS, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return ValueError(f"unknown model parameter '{key}'{hint}")


def params_from_dict(values: Mapping[str, Any], base: _core.Params | None = None) -> _core.Params:
    """A validated Params from `base` (default: the spec's defaults) with `values` applied.

    Raises ValueError naming an unknown key (with the nearest valid name) or an invalid value."""
    p = _core.Params() if base is None else base.__copy__()
    for key, value in values.items():
        if key not in _FIELDS:
            raise _unknown(key)
        current = getattr(p, key)
        if isinstance(current, bool):
            if not isinstance(value, (bool, int)) or value not in (0, 1):
                raise ValueError(f"model parameter '{key}' must be a boolean, got {value!r}")
            value = bool(value)
        elif isinstance(current, int):
            if isinstance(value, bool) or not float(value).is_integer():
                raise ValueError(f"model parameter '{key}' must be an integer, got {value!r}")
            value = int(value)
        else:
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"model parameter '{key}' must be a number, got {value!r}") from None
        setattr(p, key, value)
    p.validate()
    return p


def make_params(**values: Any) -> _core.Params:
    """Params(**values), validated: make_params(filter_factor=0.35, noise_amplitude=2.0)."""
    return params_from_dict(values)


def params_to_dict(p: _core.Params) -> dict[str, Any]:
    """Every field of `p` by name."""
    return {name: getattr(p, name) for name in _FIELDS}
