"""The robots a plan is played on: name → scene class ("point" the canonical name of the point end-effector, "floating" its alias).

NAMES and ALIASES are plain constants (a command line takes its choices from them without loading
MuJoCo); ROBOTS and `scene_class` import the scene modules on first use.
"""
from __future__ import annotations

import importlib

_CLASSES = {"point": ("sims.point.scene", "Scene"), "arm": ("sims.arm.scene", "ArmScene")}
ALIASES = {"floating": "point"}
NAMES = (*_CLASSES, *ALIASES)                 # every name a robot may be given by


def __getattr__(name):
    """ROBOTS (name → scene class), built on first use."""
    if name == "ROBOTS":
        return {k: _load(k) for k in _CLASSES}
    raise AttributeError(f"module 'sims.robots' has no attribute {name!r}")


def _load(name):
    module, cls = _CLASSES[name]
    return getattr(importlib.import_module(module), cls)


def scene_class(name):
    """The scene class of a robot name (ROBOTS or ALIASES); ValueError naming the choices otherwise."""
    try:
        return _load(ALIASES.get(name, name))
    except (KeyError, TypeError):
        raise ValueError(f"unknown robot {name!r}: one of {sorted(NAMES)}") from None
