"""MuJoCo MJX simulation of plans, the public API (plans arrive as plain arrays; sims never imports jaxto).

    sc = sims.scene_class("point")(dim=3, object_mass=20.0, half_size=0.1)     # or "arm" (sims.robots)
    ref = sc.adapt(sims.controller.playback(...))                              # a Reference per physics step
    trace = sims.rollout(sc, "mjx")(sims.controller.stack(refs), qpos0, qvel0) # or "c" (sims.engines)
    m = sims.evaluate(trace, sc.timestep, normal, sc.half_size, lo, hi)        # metrics per rollout

The names below load their module on first use (PEP 562), so that importing a light module
(sims.friction, used by the planner) loads neither MuJoCo nor MJX.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "Trace": "sims.trace", "Reference": "sims.controller", "PLAYBACKS": "sims.controller",
    "Scene": "sims.point.scene", "ArmScene": "sims.arm.scene", "RigidScene": "sims.rigid.scene",
    "ROBOTS": "sims.robots", "scene_class": "sims.robots",
    "ENGINES": "sims.engines", "Engine": "sims.engines", "rollout": "sims.engines", "stepper": "sims.engines",
    "default_engine": "sims.engines",
    "Estimate": "sims.estimation", "fit": "sims.estimation", "predict": "sims.estimation",
    "evaluate": "sims.metrics",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    """A public name of sims, imported from its module on first use."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'sims' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *_EXPORTS})
