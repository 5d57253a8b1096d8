"""The robots a plan is played on: name → scene class ("point" the canonical name of the point end-effector, "floating" its alias)."""
from __future__ import annotations

from sims.arm.scene import ArmScene
from sims.point.scene import Scene

ROBOTS = {"point": Scene, "arm": ArmScene}
ALIASES = {"floating": "point"}
NAMES = (*ROBOTS, *ALIASES)                 # every name a robot may be given by


def scene_class(name):
    """The scene class of a robot name (ROBOTS or ALIASES); ValueError naming the choices otherwise."""
    try:
        return ROBOTS[ALIASES.get(name, name)]
    except (KeyError, TypeError):
        raise ValueError(f"unknown robot {name!r}: one of {sorted(NAMES)}") from None
