"""A config as a design: its design quantities' values (:func:`nominal`) and a config with other values
(:func:`with_design`). The quantities themselves (names, keys, units, scales) are named once in
:mod:`jumpopt.config.design_space`.
"""

from __future__ import annotations

import dataclasses

from jumpopt.config.design_space import DESIGN
from jumpopt.config.schema import Config, ConfigError


def _get(obj, path):
    for a in path:
        obj = getattr(obj, a)
    return obj


def _set(obj, path, value):
    if len(path) == 1:
        return dataclasses.replace(obj, **{path[0]: value})
    return dataclasses.replace(obj, **{path[0]: _set(getattr(obj, path[0]), path[1:], value)})


def nominal(cfg: Config, names=None) -> dict:
    """The config's design values [SI] by name (``names``: a subset; default all it has)."""
    names = list(DESIGN) if names is None else list(names)
    out = {}
    for n in names:
        q = DESIGN[n]
        if q.field_path[1] == "spring" and cfg.robot.spring is None:
            raise ConfigError(f"design quantity {n!r}: the config {cfg.name!r} has no spring (robot.spring)")
        out[n] = float(_get(cfg, q.field_path))
    return out


def with_design(cfg: Config, values: dict, name: str | None = None) -> Config:
    """A copy of ``cfg`` with the design quantities ``values`` (by name, SI) set."""
    for n, v in values.items():
        if n not in DESIGN:
            raise ConfigError(f"design quantity {n!r}: expected one of {', '.join(DESIGN)}")
        cfg = _set(cfg, DESIGN[n].field_path, float(v))
    if name is not None:
        cfg = dataclasses.replace(cfg, name=name)
    return cfg

