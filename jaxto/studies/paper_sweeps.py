"""The paper's two halt-push sweeps at its published points: our α per stage beside the α it reports.

The paper's task (`halt_push_paper`, docs/formulation.md "The paper's halt-push variant"): the
workspace limit w is how far the workspace reaches from the end the object arrives at along the
motion (robot.workspace_hi = workspace_lo + w there), the desired position y* is measured back from
REFERENCE (goal = REFERENCE − y* along the motion). Its two sweeps: w = 0.5, 0.2, 0.12, 0.1 m at
y* = 0.8 m, and y* = 0.8, 0.6, 0.4 m at w = 0.5 m. Each is planned twice: in the paper variant (the
scenario as it is: the motion within timing.horizon, the halting stage's f_d chosen) and in the
canonical formulation (`halt_push`'s: no horizon, 20 N in both stages). Every task is solved from
the default first guess without a hot start, so that a point does not depend on the ones before it.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from jaxto.planning.planner import Planner
from jaxto.problem import scenario

SCENARIO = "halt_push_paper"
REFERENCE = 0.95                        # m: where y* is measured back from, along the motion
WORKSPACES = (0.5, 0.2, 0.12, 0.1)      # m: the paper's workspace limits, at POSITION_AT
POSITIONS = (0.8, 0.6, 0.4)             # m: the paper's desired positions, at WORKSPACE_AT
POSITION_AT, WORKSPACE_AT = 0.8, 0.5
PUBLISHED = {"workspace": {0.1: 7.72, 0.5: 2.23},          # α_−1 [1/s] the paper reports; α_+1 = 20 throughout
             "desired_position": {0.8: 2.23, 0.4: 1.75}}
VARIANTS = ("canonical", "paper")
CANONICAL = {"force.desired": 20.0}     # halt_push's value of what the variant sets besides its own keys
PAPER_ONLY = (("force", "desired_range"), ("cost", "desired"), ("timing", "horizon"))


def motion_axis(params) -> int:
    """The axis of the object's initial velocity (the one the sweeps move along)."""
    return int(np.argmax(np.abs(np.asarray(params["initial"]["velocity"]))))


def task(params, workspace, position):
    """params with the workspace reaching `workspace` [m] from its near end along the motion and the
    goal `position` [m] back from REFERENCE along it."""
    ax = motion_axis(params)
    lo = float(np.asarray(params["robot"]["workspace_lo"])[ax])
    p = scenario.set_path(params, f"robot.workspace_hi.{ax}", lo + workspace)
    return scenario.set_path(p, f"goal.position.{ax}", REFERENCE - position)


def variant(structure, params, name):
    """(structure, params) of the task `params` (a halt_push_paper task) in the formulation `name` (VARIANTS)."""
    if name == "paper":
        return structure, params
    if name != "canonical":
        raise ValueError(f"variant {name!r}: one of {VARIANTS}")
    params = {sect: ({k: v for k, v in table.items() if (sect, k) not in PAPER_ONLY} if isinstance(table, dict)
                     else table) for sect, table in params.items()}
    for key, value in CANONICAL.items():
        params = scenario.set_path(params, key, value)
    return dataclasses.replace(structure, free_desired=(), horizon=False), params


def _table(plans, key, values):
    published = PUBLISHED[key]
    return {key: list(values), "alpha_deformation": [p.alpha[-1] for p in plans],
            "alpha_restitution": [p.alpha[1] for p in plans],
            "published_alpha_deformation": [published.get(v) for v in values],
            "peak_force": [p.peak_force for p in plans], "contact_duration": [p.contact_duration for p in plans],
            "desired_force": [p.desired[-1] for p in plans], "status": [p.status for p in plans]}


def sweeps(workspaces=WORKSPACES, positions=POSITIONS, variants=VARIANTS):
    """(summary, curves): per variant, the workspace sweep at y* = POSITION_AT and the desired-position
    sweep at w = WORKSPACE_AT.

    summary[variant] = {"workspace": table, "desired_position": table}, each table the swept values,
    α_−1 and α_+1 [1/s], the published α_−1 (None where the paper gives none), the planned peak
    force [N], the contact duration [s], the halting stage's f_d [N] (chosen in the paper variant)
    and the solver status per point; curves[variant] = the same keys, each the list of Plans."""
    structure, params = scenario.load(SCENARIO)
    summary, curves = {}, {}
    for name in variants:
        st, base = variant(structure, params, name)
        planner = Planner(st, base, {"hot_start": False})
        ws = [planner.solve(task(base, w, POSITION_AT)) for w in workspaces]
        ds = [planner.solve(task(base, WORKSPACE_AT, y)) for y in positions]
        summary[name] = {"workspace": _table(ws, "workspace", workspaces),
                         "desired_position": _table(ds, "desired_position", positions)}
        curves[name] = {"workspace": ws, "desired_position": ds}
    return summary, curves
