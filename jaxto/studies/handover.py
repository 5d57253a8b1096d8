"""`halt_push` played on a robot: contact through the hand-over from halting to pushing, the object at y*, the peak.

The task is planned for the robot (jaxto.studies.scenes.task: on the arm, within its stiffness
limit) and its plan played once in one engine; `figures` measures the rollout against the plan over
the plan's own time (after it the end-effector holds still and the pushed object coasts away).
"""
from __future__ import annotations

import numpy as np

from jaxto.planning.planner import Planner
from jaxto.studies import scenes
from jaxto.studies.rollouts import Rollouts
from sims import metrics
from sims.controller import CONTACT_FORCE
from sims.trace import Trace

HANDOVER_WINDOW = 0.1      # s either side of the hand-over


def play(robot="arm", engine="c", source="halt_push", hold=0.2) -> dict:
    """`figures` of the scenario's plan for `robot` (a sims.robots name) played in `engine` ("c" or "mjx"),
    `hold` seconds simulated after the plan; with the plan's status, α and K = M α² per stage [N/m] and the
    robot's limit max_stiffness [N/m] (None: none)."""
    structure, params = scenes.task(source, robot)
    plan = Planner(structure, params).solve(params)
    sc = scenes.scene(params, robot)
    ref = scenes.reference(plan, sc, scenes.steps_for([plan], sc, hold))
    tr = Rollouts(sc, engine).play([ref], *scenes.initial_states(sc, [(params, 1.0)]))
    limit = params["robot"].get("max_stiffness")
    return {"robot": robot, "engine": engine, "status": plan.status,
            "alpha": {str(s): a for s, a in plan.alpha.items()},
            "stiffness": {str(s): plan.mass * a**2 for s, a in plan.alpha.items()},
            "max_stiffness": None if limit is None else float(limit),
            **figures(plan, params, sc, Trace(*(a[0] for a in tr)), ref.fn)}


def figures(plan, params, sc, trace: Trace, planned_force) -> dict:
    """The rollout `trace` (T rows, the scene's timestep apart) of a halting-and-pushing plan against it.

    planned_force: (T,) the plan's n·f per row [N]. Over the plan's time: measured and planned peak
    force [N] and peak_error (relative); contact_lost (sims.metrics: a gap over 1 mm for over 20 ms
    after first contact) and the largest tip–face gap from first contact [m]; at the hand-over (the first
    stage +1 knot) its time [s], the measured and planned force [N] and the least measured force within
    HANDOVER_WINDOW of it [N] (where the stiffness steps from K_−1 to K_+1); the object's position along −n
    at the plan's end against the goal's (desired_position) and their distance position_error [m]."""
    n, dt = plan.normal, sc.timestep
    end = int(round(plan.time[-1] / dt))
    window = Trace(*(np.asarray(a)[:end] for a in trace))
    m = metrics.evaluate(window, dt, n, sc.half_size, *scenes.workspace(params), planned_force=planned_force[:end])
    gap = metrics.gap(window, n, sc.half_size)
    first = int(np.argmax(window.force > CONTACT_FORCE))
    hand = plan.structure.knots("handover")
    k = int(round(plan.time[hand[0]] / dt)) if len(hand) else None
    w = int(round(HANDOVER_WINDOW / dt))
    y_end = float(window.y[-1] @ -n)
    goal = float(np.asarray(params["goal"]["position"]) @ -n)
    peak = float(m["peak_force"])
    return {"planned_peak_force": plan.peak_force, "measured_peak_force": peak,
            "peak_error": abs(peak - plan.peak_force) / plan.peak_force,
            "contact_lost": bool(m["contact_lost"]), "max_gap_in_contact": float(gap[first:].max()),
            "handover_time": None if k is None else k * dt,
            "handover_force": None if k is None else float(window.force[k]),
            "planned_handover_force": None if k is None else float(planned_force[k]),
            "least_force_near_handover": None if k is None else float(window.force[max(k - w, 0):k + w].min()),
            "desired_position": goal, "object_position_at_plan_end": y_end, "position_error": abs(y_end - goal)}
