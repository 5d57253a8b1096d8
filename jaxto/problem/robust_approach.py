"""The robust formulation (the scenario's optional ``[robust]`` section): an approach that stays safe
when the object's true speed differs from the estimate.

Keys (all optional; no section, no new constraint: the canonical problem is unchanged):

- ``velocity_interval = [lo, hi]``: the uncertainty set, true speed = |ẏ_0| × a factor in
  [lo, hi] (lo ≤ 1 ≤ hi); the scaled limits below are robust over it.
- ``scaled_limits = true``: the time-scaled plan stays inside the limits for every speed of the
  interval, |c̈_i| ≤ a_max / hi² and n·f_i ≤ f_max / hi² (the progress playback plays the plan at
  the rate s = true / estimated speed, so accelerations and forces scale by s²).
- ``max_advance = V`` (m/s, ≥ 0): in free motion before the first contact the end-effector moves
  toward the object at most at V, n·ċ_i ≤ V; 0: never toward it (the canonical optimum first
  rushes toward it, so that under its own clock a faster object meets it mid-manoeuvre).

Which keys are given is static, a `Robust` in the Structure; their values are the traced
parameters ``robust.velocity_interval`` and ``robust.max_advance``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from jaxto.problem import physics
from jaxto.problem.checks import entries, fail, known, real
from jaxto.problem.phases import CONTACT

KEYS = ("max_advance", "velocity_interval", "scaled_limits")


@dataclasses.dataclass(frozen=True)
class Robust:
    """The static part of the [robust] section."""

    advance: bool = False          # robust.max_advance given
    scaled_limits: bool = False
    interval: bool = False         # robust.velocity_interval given


def _flag(sect, key):
    v = sect.get(key, False)
    if not isinstance(v, bool):
        fail(f"robust.{key}", "expected true or false", v)
    return v


def check_raw(raw):
    """Check a raw scenario's [robust] section (names, types, the interval's order)."""
    sect = raw.get("robust")
    if sect is None:
        return
    if not isinstance(sect, dict):
        fail("robust", "expected a table", sect)
    known(sect, KEYS, "robust.")
    if raw.get("object", {}).get("model", "translational") != "translational":
        fail("robust", 'applies to the translational object model (object.model = "translational")')
    if "max_advance" in sect:
        v = real(sect["max_advance"])
        if v is None or v < 0:
            fail("robust.max_advance", "expected a speed in m/s, 0 or more", sect["max_advance"])
    scaled = _flag(sect, "scaled_limits")
    if "velocity_interval" in sect:
        items = entries(sect["velocity_interval"])
        if items is None or len(items) != 2:
            fail("robust.velocity_interval", "expected [low, high] factors of the estimated speed", sect["velocity_interval"])
        for i, x in enumerate(items):
            if real(x) is None:
                fail(f"robust.velocity_interval.{i}", "expected a finite number", x)
        _interval(np.asarray(items, float))
    elif scaled:
        fail("robust.scaled_limits", "needs robust.velocity_interval (the interval of object speeds)")


def _interval(v):
    lo, hi = float(v[0]), float(v[1])
    if not 0.0 <= lo <= 1.0 <= hi:
        fail("robust.velocity_interval", "expected [low, high] with 0 <= low <= 1 <= high "
             "(factors of the estimated speed; 1 is the estimate)", [lo, hi])


def parse(d):
    """(Robust or None, {"robust": {...}} traced values) of a merged, validated scenario dict."""
    sect = d.get("robust")
    if sect is None:
        return None, {}
    static = Robust(advance="max_advance" in sect, scaled_limits=sect.get("scaled_limits", False),
                    interval="velocity_interval" in sect)
    values = {}
    if static.interval:
        values["velocity_interval"] = [float(a) for a in sect["velocity_interval"]]
    if static.advance:
        values["max_advance"] = float(sect["max_advance"])
    return static, {"robust": values}


def check_params(params, structure):
    """Range checks of the traced robust values (concrete values)."""
    rb = structure.robust
    values = params.get("robust", {})
    if rb.interval:
        v = np.asarray(values.get("velocity_interval", np.zeros(0)), float)
        if v.shape != (2,) or not np.all(np.isfinite(v)):
            fail("robust.velocity_interval", "expected two finite numbers", v.tolist())
        _interval(v)
    if rb.advance:
        v = np.asarray(values.get("max_advance", np.nan), float)
        if v.shape != () or not np.isfinite(v) or v < 0:
            fail("robust.max_advance", "expected a speed in m/s, 0 or more", v.tolist())


def limit_scale(structure, params):
    """The factor on a_max and f_max: 1 / hi² with scaled limits, else 1."""
    rb = structure.robust
    if rb is None or not rb.scaled_limits:
        return 1.0
    return 1.0 / params["robust"]["velocity_interval"][1] ** 2


def approach(structure) -> np.ndarray:
    """Indices of the free knots before the first contact knot."""
    first = int(np.argmax(structure.knot_mode == CONTACT))
    return np.arange(first)


def ineq_rows(tr, z, params):
    """(group name, rows ≤ 0) of the robust rows of tr.s.robust (the scaled limits are in the
    transcription's own bounds and rows, through `limit_scale`)."""
    rb = tr.s.robust
    if rb is None or not rb.advance:
        return []
    toward = z["cd"][approach(tr.s)] @ physics.contact_normal(params)      # speed toward the object
    return [("robust: advance", toward - params["robust"]["max_advance"])]
