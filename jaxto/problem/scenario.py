"""Scenario files (TOML): loading, validation, and the split into static structure and traced parameters.

The parameters are a nested dict of float64 arrays that mirrors the file, so that a dotted key
such as ``initial.velocity.1`` names the same number in the file and in the pytree.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import importlib.resources
import tomllib
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.problem import body, robust_approach
from jaxto.problem.phases import CONTACT, FREE, Phase, Structure
from jaxto.problem.validation import SCHEMA, ScenarioError, check_params, check_raw, entries  # noqa: F401 (ScenarioError re-exported)

BUILTIN = ("halt", "halt_push", "halt_offcentre", "halt_push_paper")

DEFAULTS = {
    "method": "aware",
    "dimension": 3,
    "object": {"mass": 20.0, "half_size": 0.1, "rolling_friction": 0.0},
    "robot": {"max_acceleration": 10.0, "max_force": 200.0, "velocity_jump": 0.0},
    "force": {"desired": 20.0, "alpha": [0.5, 20.0]},
    "timing": {"dt": [0.005, 0.2]},
    "cost": {"alpha": 1.0, "acceleration": 1e-2, "force": 1e-4, "duration": 0.0},
}


def read(source: str | Path) -> dict:
    """The raw scenario dict of a file path or a built-in name (BUILTIN: ``halt``, ``halt_push``, ...)."""
    try:
        p = Path(source)
        if str(source) in BUILTIN and not p.exists():
            text = importlib.resources.files("jaxto.scenarios").joinpath(f"{source}.toml").read_text()
        else:
            text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{source}: no such file, and not a built-in scenario {BUILTIN}") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{source}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except (OSError, ValueError) as e:      # a directory, no permission, a NUL in the name...
        raise ScenarioError(f"{source}: cannot read: {getattr(e, 'strerror', None) or e}") from None
    try:
        return tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as e:
        raise ScenarioError(f"{source}: not valid TOML: {e}") from None


def load(source: str | Path):
    """(Structure, params) of a scenario file or built-in name; errors name the file."""
    raw = read(source)
    try:
        return parse(raw)
    except ScenarioError as e:
        raise ScenarioError(f"{source}: {e}") from None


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


def parse(raw: dict):
    """Validate a raw scenario dict (see ``validate``); return (Structure, params)."""
    checked = check_raw(raw)
    d = _merge(raw)
    dim, goal = d["dimension"], d.get("goal", {})
    params = {}
    for sect, keys in SCHEMA.items():
        params[sect] = {}
        for k, (shape, _) in keys.items():
            v = d[sect].get(k) if sect in d else None
            if shape == "scalar":
                params[sect][k] = float(v)
            elif shape in ("vector", "interval"):
                params[sect][k] = [0.0] * dim if v is None else [float(a) for a in entries(v)]
            elif shape == "optional" and v is not None:
                params[sect][k] = float(v)
    phases = tuple(Phase(FREE if p["mode"] == "free" else CONTACT, int(p.get("stage", 0)), int(p["knots"]))
                   for p in d["phase"])
    rigid, extra = body.parse(d, dim)
    for sect, table in extra.items():
        params[sect].update(table)
    robust_static, robust_params = robust_approach.parse(d)
    params.update(robust_params)
    structure = Structure(phases=phases, dim=dim, method=d["method"], goal_velocity="velocity" in goal,
                          goal_position="position" in goal, body=rigid, robust=robust_static,
                          friction=float(d["object"]["rolling_friction"]) > 0,
                          stiffness_limit="max_stiffness" in d["robot"],
                          free_desired=tuple(s for s in checked["stages"] if s in checked["desired_range"]),
                          horizon="horizon" in d["timing"])
    if structure.free_desired:
        params["force"]["desired_range"] = [[float(a) for a in entries(checked["desired_range"][s])]
                                            for s in structure.free_desired]
        params["cost"].setdefault("desired", 0.0)
    table = checked["desired"]
    params["force"]["desired"] = [float(table[s] if table else d["force"]["desired"]) for s in checked["stages"]]
    check_params(params, structure)
    return structure, to_arrays(params)


def with_friction(structure):
    """The structure whose planners also take tasks with rolling friction (μ_r > 0): for studies
    and pipelines that set μ_r on a frictionless scenario (the estimated μ_r of `jaxto experiment`)."""
    return dataclasses.replace(structure, friction=True)


def with_stiffness_limit(structure, params, max_stiffness):
    """(structure, params) of the task planned within a robot's stiffness limit K_max [N/m]
    (robot.max_stiffness, replacing the scenario's own): for studies that set it from a robot's model."""
    robot = {**params["robot"], "max_stiffness": jnp.asarray(float(max_stiffness), jnp.float64)}
    return dataclasses.replace(structure, stiffness_limit=True), {**params, "robot": robot}


def to_arrays(tree):
    """The nested dict of JAX float64 arrays of a nested dict of numbers and lists (put on the device
    from NumPy: a conversion by jnp.asarray compiles a small function per shape)."""
    return {k: to_arrays(v) if isinstance(v, dict) else jax.device_put(np.asarray(v, dtype=np.float64))
            for k, v in tree.items()}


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
    _no_such(params, key)


def _no_such(params, key):
    names = [f"{sect}.{k}" for sect, table in params.items() if isinstance(table, dict) for k in table]
    stem, _, index = key.rpartition(".") if key[-1:].isdigit() else (key, "", "")
    close = difflib.get_close_matches(stem, names, n=1)
    hint = (f"did you mean '{close[0]}{'.' + index if index else ''}'?" if close
            else "e.g. initial.velocity.1, object.mass, robot.workspace_hi.1")
    raise ScenarioError(f"{key}: no such parameter; {hint}")


def get_path(params, key: str):
    node = params
    for p in key.split("."):
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif p.isdigit() and hasattr(node, "shape") and node.ndim == 1 and int(p) < node.shape[0]:
            node = node[int(p)]
        else:
            _no_such(params, key)
    return node
