"""Validation of the rotating object's keys (object.model = "rigid"), in the style of `validate`.

Keys: object.model, shape, inertia, points, contact_point; initial.orientation,
initial.angular_velocity; goal.spin, goal.max_rotation, goal.drift.  All but object.model need the rigid
model; the spline needs points and a contact point; its points go counter-clockwise about the
centre of mass (the body frame's origin).
"""
from __future__ import annotations

import numpy as np

from jaxto.problem import body, surfaces
from jaxto.problem.checks import entries, fail, real, show

KEYS = {"object": ("model", "shape", "inertia", "points", "contact_point"),
        "initial": ("orientation", "angular_velocity"),
        "goal": ("spin", "max_rotation", "drift")}
MIN_POINTS, MAX_POINTS = 4, 200
CENTROID_TOL = 0.02       # of the curve's size: how far the centroid may sit from the origin


def _numbers(key, v, n):
    """v as n finite floats (a number when n is None)."""
    if n is None:
        if real(v) is None:
            fail(key, "expected a finite number", v)
        return real(v)
    items = entries(v)
    if items is None or len(items) != n:
        fail(key, f"expected a list of {n} numbers", v)
    for i, x in enumerate(items):
        if real(x) is None:
            fail(f"{key}.{i}", "expected a finite number", x)
    return [real(x) for x in items]


def _angular(key, v, dim):
    """A scalar in the plane; in space 3 numbers (a scalar too for an isotropic inertia)."""
    if dim == 2 or (key == "object.inertia" and real(v) is not None):
        return _numbers(key, v, None)
    return _numbers(key, v, 3)


def check_raw(raw, dim):
    """Check the rigid-object keys of a raw scenario (types, names, combinations)."""
    obj = raw.get("object", {})
    model = obj.get("model", "translational")
    if not isinstance(model, str) or model not in body.MODELS:
        fail("object.model", 'expected "translational" or "rigid"', model)
    if model != "rigid":
        for sect, keys in KEYS.items():
            for k in keys:
                if k != "model" and k in raw.get(sect, {}):
                    fail(f"{sect}.{k}", 'needs object.model = "rigid" (the default model only translates)')
        return
    if dim == 1:
        fail("object.model", "the rigid model needs dimension 2 (planar yaw) or 3", dim)
    shape = obj.get("shape", "box")
    if not isinstance(shape, str) or shape not in surfaces.SHAPES:
        fail("object.shape", 'expected "box", "sphere" or "spline"', shape)
    if "inertia" in obj:
        j = _angular("object.inertia", obj["inertia"], dim)
        for i, a in enumerate(np.atleast_1d(j)):
            if not a > 0:
                fail("object.inertia" + ("" if np.ndim(j) == 0 else f".{i}"), "must be positive", a)
    for k in ("orientation", "angular_velocity"):
        if k in raw.get("initial", {}):
            _angular(f"initial.{k}", raw["initial"][k], dim)
    for k, rule in (("spin", 0.0), ("max_rotation", 1e-12), ("drift", 0.0)):
        if k in raw.get("goal", {}):
            v = _numbers(f"goal.{k}", raw["goal"][k], None)
            if v < rule:
                fail(f"goal.{k}", "must not be negative" if rule == 0 else "must be positive", v)
    if shape == "spline":
        _points(obj.get("points"))
        if "contact_point" not in obj:
            fail("object.contact_point", "missing; the spline needs the contact point's parameter s "
                 "(a number in [0, 1), or a range [low, high] for the planner to choose)")
    elif "points" in obj:
        fail("object.points", f'only the spline shape has points (object.shape = "{shape}")')
    if "contact_point" in obj:
        _contact_point(obj["contact_point"], shape)


def _points(v):
    items = entries(v)
    if items is None or not MIN_POINTS <= len(items) <= MAX_POINTS:
        fail("object.points", f"expected a list of {MIN_POINTS} to {MAX_POINTS} [x, y] points", v)
    pts = np.array([_numbers(f"object.points.{i}", p, 2) for i, p in enumerate(items)])
    step = np.linalg.norm(pts - np.roll(pts, -1, 0), axis=1)
    size = float(np.max(np.linalg.norm(pts, axis=1)))
    for i in np.flatnonzero(step <= 1e-9 * max(size, 1e-12)):
        fail(f"object.points.{(i + 1) % len(pts)}", f"repeats point {i}", pts[(i + 1) % len(pts)].tolist())
    area, centroid, _, _ = body.polygon_moments(pts)
    if not area > 0:
        fail("object.points", "must go counter-clockwise around the object (the signed area is negative)")
    if np.linalg.norm(centroid) > CENTROID_TOL * size:
        fail("object.points", f"the body frame's origin must be the centre of mass: the curve's centroid is at "
             f"{show(np.round(centroid, 6).tolist())}; shift the points by its negative")


def _contact_point(v, shape):
    if isinstance(v, (list, tuple)) or entries(v) is not None:
        lo, hi = _numbers("object.contact_point", v, 2)
        if not lo < hi or hi - lo >= 1.0:
            fail("object.contact_point", "expected a range [low, high] with low < high < low + 1", [lo, hi])
        if shape == "box" and np.floor(8 * lo + 1 + 1e-12) // 2 != np.floor(8 * hi + 1 - 1e-12) // 2:
            fail("object.contact_point", "the range crosses a corner of the box (each face spans 0.25 of s; "
                 "the +x face is centred at s = 0, the +y face at 0.25)", [lo, hi])
    else:
        _numbers("object.contact_point", v, None)


def check_params(params, structure):
    """Range checks of the rigid model's traced parameters (concrete values)."""
    obj = params["object"]
    r = structure.body.rot_dim(structure.dim)
    for key, want in (("object.inertia", (r,)), ("object.contact_point", (2,)),
                      ("initial.orientation", (r,)), ("initial.angular_velocity", (r,))):
        sect, k = key.split(".")
        x = np.asarray(params[sect][k], float)
        if x.shape != want:
            fail(key, f"expected shape {want}", x.shape)
        if not np.all(np.isfinite(x)):
            fail(key, "expected finite numbers", x.tolist())
    if not np.all(np.asarray(obj["inertia"]) > 0):
        fail("object.inertia", "must be positive", np.asarray(obj["inertia"]).tolist())
    if structure.dim == 3 and abs(float(np.asarray(params["initial"]["orientation"])[1])) > 1.4:
        fail("initial.orientation.1", "the pitch must stay clear of ±90° (roll-pitch-yaw angles)",
             float(np.asarray(params["initial"]["orientation"])[1]))
