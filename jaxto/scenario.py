"""Scenario files (TOML): loading, validation, and the split into static structure and traced parameters.

The parameters are a nested dict of float64 arrays that mirrors the file, so that a dotted key
such as ``initial.velocity.1`` names the same number in the file and in the pytree.
"""
from __future__ import annotations

import copy
import importlib.resources
import math
import tomllib
from pathlib import Path

import jax.numpy as jnp

from .phases import CONTACT, FREE, Phase, Structure

BUILTIN = ("halt", "halt_push")


class ScenarioError(ValueError):
    """A scenario that cannot be planned; the message names the offending key."""


DEFAULTS = {
    "method": "aware",
    "dimension": 3,
    "object": {"mass": 20.0, "half_size": 0.1, "rolling_friction": 0.0},
    "robot": {"max_acceleration": 10.0, "max_force": 200.0, "velocity_jump": 0.0},
    "force": {"desired": 20.0, "alpha": [0.5, 20.0]},
    "timing": {"dt": [0.005, 0.2]},
    "cost": {"alpha": 1.0, "acceleration": 1e-2, "force": 1e-4, "duration": 0.0},
}
VECTORS = {"initial": ("position", "velocity", "ee_position"), "goal": ("velocity", "position"),
           "robot": ("workspace_lo", "workspace_hi")}
SCALARS = {"object": ("mass", "half_size", "rolling_friction"),
           "robot": ("max_acceleration", "max_force", "velocity_jump"),
           "cost": ("alpha", "acceleration", "force", "duration")}
KNOWN = {"method", "dimension", "object", "initial", "goal", "robot", "force", "timing", "cost", "phase"}


def read(source: str | Path) -> dict:
    """The raw scenario dict of a file path or a built-in name (``halt``, ``halt_push``)."""
    p = Path(source)
    if str(source) in BUILTIN and not p.exists():
        text = importlib.resources.files("jaxto.scenarios").joinpath(f"{source}.toml").read_text()
    else:
        if not p.exists():
            raise ScenarioError(f"{source}: no such file, and not a built-in scenario {BUILTIN}")
        text = p.read_text()
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{source}: not valid TOML: {e}") from None


def load(source: str | Path):
    """(Structure, params) of a scenario file or built-in name."""
    return parse(read(source))


def _merge(raw: dict) -> dict:
    out = copy.deepcopy(DEFAULTS)
    for k, v in raw.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k].update(v)
        else:
            out[k] = v
    if raw.get("method") == "agnostic" and "duration" not in raw.get("cost", {}):
        out["cost"]["duration"] = 1.0
    return out


def _number(d, sect, key, *, positive=False, nonneg=False):
    v = d.get(sect, {}).get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{sect}.{key}: expected a finite number, got {v!r}")
    if positive and v <= 0:
        raise ScenarioError(f"{sect}.{key}: must be positive, got {v}")
    if nonneg and v < 0:
        raise ScenarioError(f"{sect}.{key}: must not be negative, got {v}")
    return float(v)


def _vector(d, sect, key, n):
    v = d.get(sect, {}).get(key)
    if (not isinstance(v, list) or len(v) != n
            or not all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a) for a in v)):
        raise ScenarioError(f"{sect}.{key}: expected a list of {n} finite numbers (dimension = {n}), got {v!r}")
    return [float(a) for a in v]


def _interval(d, sect, key, *, positive=True):
    v = d.get(sect, {}).get(key)
    ok = isinstance(v, list) and len(v) == 2 and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in v)
    if not ok or not (v[0] <= v[1]) or (positive and v[0] <= 0):
        raise ScenarioError(f"{sect}.{key}: expected [low, high] with 0 < low <= high, got {v!r}")
    return [float(a) for a in v]


def _phases(d):
    raw = d.get("phase")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError("phase: at least one [[phase]] table is needed")
    out = []
    for i, p in enumerate(raw):
        mode = p.get("mode")
        if mode not in ("free", "contact"):
            raise ScenarioError(f"phase[{i}].mode: expected \"free\" or \"contact\", got {mode!r}")
        knots = p.get("knots")
        if isinstance(knots, bool) or not isinstance(knots, int) or knots < 1:
            raise ScenarioError(f"phase[{i}].knots: expected a positive integer, got {knots!r}")
        stage = p.get("stage", 0 if mode == "free" else None)
        if mode == "contact" and stage not in (-1, 1):
            raise ScenarioError(f"phase[{i}].stage: a contact phase needs stage -1 or 1, got {stage!r}")
        if mode == "free" and stage != 0:
            raise ScenarioError(f"phase[{i}].stage: a free phase has no stage, got {stage!r}")
        out.append(Phase(FREE if mode == "free" else CONTACT, int(stage), knots))
    return tuple(out)


def parse(raw: dict):
    """Validate a raw scenario dict; return (Structure, params)."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario: expected a table of keys")
    unknown = set(raw) - KNOWN
    if unknown:
        raise ScenarioError(f"{sorted(unknown)[0]}: unknown key (known: {', '.join(sorted(KNOWN))})")
    d = _merge(raw)
    if d["method"] not in ("aware", "agnostic"):
        raise ScenarioError(f"method: expected \"aware\" or \"agnostic\", got {d['method']!r}")
    dim = d["dimension"]
    if dim not in (1, 2, 3) or isinstance(dim, bool):
        raise ScenarioError(f"dimension: expected 1, 2 or 3, got {dim!r}")
    if "initial" not in d:
        raise ScenarioError("initial: the [initial] table (position, velocity, ee_position) is missing")
    goal = d.get("goal", {})
    if not ({"velocity", "position"} & set(goal)):
        raise ScenarioError("goal: give goal.velocity and/or goal.position")
    phases = _phases(d)
    if not any(p.mode == CONTACT for p in phases):
        raise ScenarioError("phase: at least one contact phase is needed")

    params = {sect: {} for sect in ("object", "initial", "goal", "robot", "force", "timing", "cost")}
    for sect, keys in SCALARS.items():
        for k in keys:
            params[sect][k] = _number(d, sect, k, positive=k in ("mass", "half_size", "max_acceleration", "max_force"),
                                      nonneg=k in ("rolling_friction", "velocity_jump") or sect == "cost")
    for sect, keys in VECTORS.items():
        for k in keys:
            if sect == "goal" and k not in goal:
                params[sect][k] = [0.0] * dim
            elif sect == "robot" and k not in d.get("robot", {}):
                raise ScenarioError(f"robot.{k}: missing (the workspace box)")
            else:
                params[sect][k] = _vector(d, sect, k, dim)
    if math.hypot(*params["initial"]["velocity"]) == 0:
        raise ScenarioError("initial.velocity: must be non-zero (it defines the contact normal)")
    lo, hi = params["robot"]["workspace_lo"], params["robot"]["workspace_hi"]
    if any(a >= b for a, b in zip(lo, hi)):
        raise ScenarioError("robot.workspace_lo: must be below robot.workspace_hi in every axis")
    if any(not (a <= c <= b) for a, c, b in zip(lo, params["initial"]["ee_position"], hi)):
        raise ScenarioError("initial.ee_position: the end-effector must start inside the workspace box")
    params["timing"]["dt"] = _interval(d, "timing", "dt")
    params["force"]["alpha"] = _interval(d, "force", "alpha")

    structure = Structure(phases=phases, dim=dim, method=d["method"],
                          goal_velocity="velocity" in goal, goal_position="position" in goal)
    params["force"]["desired"] = _desired(d["force"].get("desired"), structure.force_stages)
    return structure, to_arrays(params)


def _desired(v, stages):
    if isinstance(v, dict):
        try:
            table = {int(k): v[k] for k in v}
        except ValueError:
            raise ScenarioError(f"force.desired: stage keys must be \"-1\" or \"1\", got {sorted(v)}") from None
        missing = [s for s in stages if s not in table]
        if missing:
            raise ScenarioError(f"force.desired: no value for stage {missing[0]}")
        vals = [table[s] for s in stages]
    else:
        vals = [v] * len(stages)
    for x in vals:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not (x > 0 and math.isfinite(x)):
            raise ScenarioError(f"force.desired: expected a positive number, got {x!r}")
    return [float(x) for x in vals]


def to_arrays(tree):
    return {k: to_arrays(v) if isinstance(v, dict) else jnp.asarray(v, dtype=jnp.float64) for k, v in tree.items()}


def set_path(params, key: str, value):
    """A copy of params with the number at dotted ``key`` (e.g. ``initial.velocity.1``) replaced."""
    parts = key.split(".")
    out = dict(params)
    node, parent = out, None
    for p in parts[:-1]:
        if not isinstance(node, dict) or p not in node:
            break
        node[p] = dict(node[p]) if isinstance(node[p], dict) else node[p]
        parent, node = node, node[p]
    last = parts[-1]
    if isinstance(node, dict) and last in node:
        node[last] = jnp.broadcast_to(jnp.asarray(value, jnp.float64), jnp.shape(node[last])) + 0.0
        return out
    if not isinstance(node, dict) and last.isdigit() and parent is not None:
        arr = parent[parts[-2]]
        if int(last) >= arr.shape[0]:
            raise ScenarioError(f"{key}: index {last} out of range (length {arr.shape[0]})")
        parent[parts[-2]] = arr.at[int(last)].set(value)
        return out
    raise ScenarioError(f"{key}: no such parameter (e.g. initial.velocity.1, object.mass, robot.workspace_hi.1)")


def get_path(params, key: str):
    node = params
    for p in key.split("."):
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif p.isdigit() and hasattr(node, "shape") and node.ndim == 1 and int(p) < node.shape[0]:
            node = node[int(p)]
        else:
            raise ScenarioError(f"{key}: no such parameter (e.g. initial.velocity.1, object.mass, robot.workspace_hi.1)")
    return node
