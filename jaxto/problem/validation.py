"""Scenario validation: the types and names of a raw scenario, the ranges of a params pytree.

Every failure is a ``ScenarioError`` (a ``ValueError``) with a one-line message
``key: what is wrong (got X)``; ``scenario.load`` prefixes the file.  ``check_raw`` runs on the
dict read from TOML (or given in Python); ``check_params`` on the traced parameters, so that
values set programmatically (``scenario.set_path``, sweeps) meet the same range rules.
"""
from __future__ import annotations

import math

import jax
import numpy as np

from jaxto.problem import body_validation, robust_approach
from jaxto.problem.checks import (  # noqa: F401
    NOTHING,
    ScenarioError,
    entries,
    fail,
    integer,
    key_name,
    known,
    missing_or_bad,
    real,
    show,
)

METHODS = ("aware", "agnostic")
MODES = ("free", "contact")
MAX_KNOTS = 1000          # per phase: beyond this a typo, not a task

# section -> key -> (shape, rule); shape "scalar" | "vector" (length = dimension) |
# "interval" ([low, high]) | "desired" (a number, or a table by contact stage) |
# "optional" (a number in the parameters only where the scenario gives it) | "stage intervals" (a
# table by contact stage of [low, high], in the parameters one row per stage given, only where given)
SCHEMA = {
    "object": {"mass": ("scalar", "positive"), "half_size": ("scalar", "positive"),
               "rolling_friction": ("scalar", "nonneg")},
    "initial": {"position": ("vector", None), "velocity": ("vector", None), "ee_position": ("vector", None),
                "ee_velocity": ("vector", None)},   # optional, zero by default (a re-plan starts moving)
    "goal": {"velocity": ("vector", None), "position": ("vector", None)},
    "robot": {"workspace_lo": ("vector", None), "workspace_hi": ("vector", None),
              "max_acceleration": ("scalar", "positive"), "max_force": ("scalar", "positive"),
              "velocity_jump": ("scalar", "nonneg"),
              "max_stiffness": ("optional", "positive")},    # N/m; absent: no limit (Structure.stiffness_limit)
    "force": {"desired": ("desired", "positive"), "alpha": ("interval", "positive"),
              "desired_range": ("stage intervals", "positive")},  # N; its stages' f_d decision variables in it
    "timing": {"dt": ("interval", "positive"),
               "horizon": ("optional", "positive")},                # s; given: the motion's total time at most this
    "cost": {**{k: ("scalar", "nonneg") for k in ("alpha", "acceleration", "force", "duration")},
             "desired": ("optional", "nonneg")},                    # per N of f_d; only with force.desired_range
}
TOP = ("method", "dimension", *SCHEMA, "phase", "robust")
PHASE_KEYS = ("mode", "stage", "knots")
REQUIRED = {"initial.position": "the object's initial position", "initial.velocity": "the object's initial velocity",
            "initial.ee_position": "the end-effector's start", "robot.workspace_lo": "the workspace box",
            "robot.workspace_hi": "the workspace box"}
def _typed(key, v, shape, dim):
    if shape in ("scalar", "optional") or (shape == "desired" and not isinstance(v, dict)):
        if real(v) is None:
            fail(key, "expected a finite number", v)
    elif shape == "desired":
        for s, x in v.items():
            if real(x) is None:
                fail(f"{key}.{key_name(s)}", "expected a finite number", x)
    elif shape == "stage intervals":
        if not isinstance(v, dict) or not v:
            fail(key, 'expected a table by contact stage of [low, high], e.g. { "-1" = [1.0, 200.0] }', v)
        for s, x in v.items():
            _typed(f"{key}.{key_name(s)}", x, "interval", dim)
    else:
        n = dim if shape == "vector" else 2
        items = entries(v)
        if items is None or len(items) != n:
            what = f"a list of {n} numbers (dimension = {dim})" if shape == "vector" else "[low, high]"
            fail(key, f"expected {what}", v)
        for i, x in enumerate(items):
            if real(x) is None:
                fail(f"{key}.{i}", "expected a finite number", x)


def _phases(raw):
    """Check the [[phase]] list; return its contact stages in order of first appearance."""
    if raw is NOTHING:
        fail("phase", "missing: at least one [[phase]] table is needed")
    if not isinstance(raw, list) or not raw:
        fail("phase", "expected a non-empty list of [[phase]] tables", raw)
    stages, prev = [], None          # prev: the previous phase's stage (None in free motion)
    for i, p in enumerate(raw):
        key = f"phase[{i}]"
        if not isinstance(p, dict):
            fail(key, "expected a table with mode, stage, knots", p)
        known(p, PHASE_KEYS, key + ".")
        mode, knots = p.get("mode", NOTHING), p.get("knots", NOTHING)
        if not isinstance(mode, str) or mode not in MODES:
            missing_or_bad(f"{key}.mode", 'expected "free" or "contact"', mode)
        stage = p.get("stage", 0 if mode == "free" else NOTHING)
        if not integer(knots) or not 1 <= knots <= MAX_KNOTS:
            missing_or_bad(f"{key}.knots", f"expected an integer from 1 to {MAX_KNOTS}", knots)
        if mode == "free":
            if not integer(stage) or stage != 0:
                fail(f"{key}.stage", "a free phase has no stage", stage)
            prev = None
            continue
        if not integer(stage) or stage not in (-1, 1):
            missing_or_bad(f"{key}.stage", "a contact phase needs stage -1 or 1", stage)
        if stage == 1 and prev is None:
            fail(f"{key}.stage", "stage 1 (restitution) must follow a stage -1 phase in contact", stage)
        if stage == -1 and prev == 1:
            fail(f"{key}.stage", "stage -1 cannot follow stage 1 without a free phase between", stage)
        prev = int(stage)
        if prev not in stages:
            stages.append(prev)
    if not stages:
        fail("phase", "at least one contact phase is needed")
    return tuple(stages)


def _stage_keys(v, stages, key="force.desired", every=True):
    """The by-stage table `key` keyed by int stage; its keys must be the phases' stages (every one if `every`)."""
    table = {}
    for k in v:
        try:
            s = int(k) if isinstance(k, (str, int)) and not isinstance(k, bool) else None
        except ValueError:
            s = None
        if s not in stages:
            fail(f"{key}.{key_name(k)}", f"no contact phase has this stage (stages: {list(stages)})")
        table[s] = v[k]
    for s in stages if every else ():
        if s not in table:
            fail(key, f"no value for stage {s}", v)
    return table


def check_raw(raw) -> dict:
    """Check a raw scenario's names and types; return {"stages": ..., "desired": {stage: value}}."""
    if not isinstance(raw, dict):
        fail("scenario", "expected a table of keys", raw)
    known(raw, TOP)
    method = raw.get("method", "aware")
    if not isinstance(method, str) or method not in METHODS:
        fail("method", 'expected "aware" or "agnostic"', method)
    dim = raw.get("dimension", 3)
    if not integer(dim) or dim not in (1, 2, 3):
        fail("dimension", "expected 1, 2 or 3", dim)
    for sect, keys in SCHEMA.items():
        table = raw.get(sect, {})
        if not isinstance(table, dict):
            fail(sect, "expected a table", table)
        known(table, (*keys, *body_validation.KEYS.get(sect, ())), sect + ".")
        for k, (shape, _) in keys.items():
            if k in table:
                _typed(f"{sect}.{k}", table[k], shape, dim)
    for key, what in REQUIRED.items():
        sect, k = key.split(".")
        if k not in raw.get(sect, {}):
            fail(key, f"missing ({what})")
    if not {"velocity", "position"} & set(raw.get("goal", {})):
        fail("goal", "missing: give goal.velocity and/or goal.position")
    body_validation.check_raw(raw, dim)
    stages = _phases(raw.get("phase", NOTHING))
    robust_approach.check_raw(raw)
    desired, ranges = raw.get("force", {}).get("desired"), raw.get("force", {}).get("desired_range", {})
    return {"stages": stages, "desired": _stage_keys(desired, stages) if isinstance(desired, dict) else None,
            "desired_range": _stage_keys(ranges, stages, "force.desired_range", every=False)}


def _leaf(params, key):
    node = params
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            fail(key, "missing from the parameters")
        node = node[part]
    try:
        return np.asarray(node, dtype=float)
    except (TypeError, ValueError):
        fail(key, "expected numbers", node)


def check_params(params, structure) -> None:
    """Range checks on a params pytree of concrete values (skipped when any leaf is traced)."""
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(params)):
        return
    dim, stages = structure.dim, structure.force_stages
    v = {}
    for sect, keys in SCHEMA.items():
        for k, (shape, rule) in keys.items():
            key = f"{sect}.{k}"
            if shape in ("optional", "stage intervals") and k not in params.get(sect, {}):
                continue
            x = v[key] = _leaf(params, key)
            if shape == "stage intervals" and not getattr(structure, "free_desired", ()):
                continue                                          # named by _free_desired
            want = {"scalar": (), "optional": (), "vector": (dim,), "interval": (2,), "desired": (len(stages),),
                    "stage intervals": (len(getattr(structure, "free_desired", ())), 2)}[shape]
            if x.shape != want:
                fail(key, f"expected shape {want}", x.shape)
            flat = x.reshape(-1)
            ok = np.isfinite(flat)
            ok &= flat > 0 if rule == "positive" else (flat >= 0 if rule == "nonneg" else True)
            for i, a in enumerate(() if ok.all() else flat):    # the message names the first bad element
                at = key if shape in ("scalar", "optional") else (f"{key} (stage {stages[i]})" if shape == "desired"
                                                     else f"{key}.{i}")
                if not math.isfinite(a):
                    fail(at, "expected a finite number", float(a))
                if rule == "positive" and not a > 0:
                    fail(at, "must be positive", float(a))
                if rule == "nonneg" and not a >= 0:
                    fail(at, "must not be negative", float(a))
            if shape == "interval" and not flat[0] <= flat[1]:
                fail(key, "expected [low, high] with low <= high", flat.tolist())
            for s, (lo, hi) in zip(structure.free_desired, x) if shape == "stage intervals" else ():
                if not lo <= hi:
                    fail(f"{key}.{s}", "expected [low, high] with low <= high", [float(lo), float(hi)])
    if not getattr(structure, "friction", True) and v["object.rolling_friction"] > 0:
        fail("object.rolling_friction", "this planner was built for frictionless tasks (the scenario's "
             "μ_r = 0); build it from scenario.with_friction(structure)", float(v["object.rolling_friction"]))
    _stiffness_limit(v, structure)
    _free_desired(v, structure)
    if not np.any(v["initial.velocity"] != 0):
        fail("initial.velocity", "must be non-zero (it defines the contact normal)", v["initial.velocity"].tolist())
    lo, hi, c0 = v["robot.workspace_lo"], v["robot.workspace_hi"], v["initial.ee_position"]
    for i in range(dim):
        if not lo[i] < hi[i]:
            fail(f"robot.workspace_lo.{i}", f"must be below robot.workspace_hi.{i} = {hi[i]:g}", float(lo[i]))
        if not lo[i] <= c0[i] <= hi[i]:
            fail(f"initial.ee_position.{i}", f"the end-effector must start inside the workspace "
                 f"[{lo[i]:g}, {hi[i]:g}]", float(c0[i]))
    if getattr(structure, "body", None) is not None:
        body_validation.check_params(params, structure)
    if getattr(structure, "robust", None) is not None:
        robust_approach.check_params(params, structure)


def _stiffness_limit(v, structure):
    """robot.max_stiffness is in the parameters exactly where the structure plans with it."""
    given, planned = "robot.max_stiffness" in v, getattr(structure, "stiffness_limit", False)
    if planned and not given:
        fail("robot.max_stiffness", "missing from the parameters: this planner was built with a stiffness limit")
    if given and not planned:
        fail("robot.max_stiffness", "this planner was built without a stiffness limit; build it from "
             "scenario.with_stiffness_limit(structure, params, K)", float(v["robot.max_stiffness"]))


def _free_desired(v, structure):
    """force.desired_range, cost.desired and timing.horizon are in the parameters exactly where the structure
    plans with them; a free f_d needs the aware cd-DS of a translating object, and its stage's range holds
    the task's f_d (where the solve starts); the horizon leaves room for every phase's shortest ΔT."""
    free = getattr(structure, "free_desired", ())
    for key, planned, built in (("force.desired_range", bool(free), "a free desired force"),
                                ("cost.desired", bool(free), "a free desired force"),
                                ("timing.horizon", getattr(structure, "horizon", False), "a horizon")):
        if planned and key not in v:
            fail(key, f"missing from the parameters: this planner was built with {built}")
        if key in v and not planned:
            fail(key, "given to a planner built without it (cost.desired needs force.desired_range); build the "
                 "planner from a scenario that has it", v[key].tolist())
    if free and (structure.method == "agnostic" or getattr(structure, "body", None) is not None):
        fail("force.desired_range", "a free desired force needs the impact-aware cd-DS of a translating "
             'object (method = "aware", no object.model)')
    for s, (lo, hi) in zip(free, v.get("force.desired_range", ())):
        f = v["force.desired"][structure.force_stages.index(s)]
        if not lo <= f <= hi:
            fail(f"force.desired (stage {s})", f"must lie in force.desired_range.{s} = [{lo:g}, {hi:g}]", float(f))
    if "timing.horizon" in v:
        shortest = sum(p.knots for p in structure.phases) * v["timing.dt"][0]
        if not v["timing.horizon"] >= shortest:
            fail("timing.horizon", f"shorter than every phase at its shortest ΔT (Σ knots × timing.dt.0 = "
                 f"{shortest:g} s)", float(v["timing.horizon"]))
