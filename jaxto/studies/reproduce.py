"""The paper's simulation studies, planned by jaxto and played in MJX (`jaxto reproduce`).

(a) compliance-only at impact, in the default rigid contact and in the contact calibrated to the
paper's impact (sims.contact "paper", with the impact-aware plan played there too), (b)
impact-agnostic against impact-aware on `halt` (with a MuJoCo C-engine cross-check of the MJX
rollout), (c) `halt_push` over workspace limits and desired positions; the paper's own halt-push
sweeps beside its published numbers are `jaxto.studies.paper_sweeps`. Each study returns plain
data: a summary dict and the curves to draw. The tasks are planned for the robot they are played
on (`task_planner`: within its stiffness limit).
"""
from __future__ import annotations

import jax
import numpy as np

import sims.contact
import sims.engines
from jaxto.planning.planner import Planner
from jaxto.problem import scenario
from jaxto.studies import baselines, scenes
from jaxto.studies.rollouts import Rollouts
from sims import metrics
from sims.trace import Trace


def task_planner(source, robot="point"):
    """(Planner, params) of a scenario's task as planned for `robot` (jaxto.studies.scenes.task)."""
    structure, params = scenes.task(source, robot)
    return Planner(structure, params), params


def default_engine(robot):
    """The engine the studies play on `robot` (a sims.robots name) unless told otherwise: MJX on an accelerator,
    the robot's own default (sims.engines.default_engine) on a CPU."""
    return "mjx" if jax.default_backend() != "cpu" else sims.engines.default_engine(scenes.scene_class(robot))


class Sim:
    """The studies' scene of a task and its rollouts in one engine, a batch per call (MJX: compiled once per batch shape).

    robot: a sims.robots name (scenes.scene); engine: one of the scene's engines, "mjx" or "c" (the
    arm's MJX step is slow on CPU); contact: the scene's contact model (sims.contact.CONTACTS).
    """

    def __init__(self, params, robot="point", engine="mjx", contact="rigid"):
        self.robot = robot
        self.scene = scenes.scene(params, robot, contact)
        self.engine = engine
        self.rollouts = Rollouts(self.scene, engine)

    def play(self, refs, params_list) -> Trace:
        """The Trace (B, T, …) float64 of references refs[b] played from the initial state of task params_list[b]."""
        return self.rollouts.play(refs, *scenes.initial_states(self.scene, [(p, 1.0) for p in params_list]))

    def time(self, steps):
        """(steps,) time of each Trace row [s]."""
        return (np.arange(steps) + 1) * self.scene.timestep


def _row(m, i):
    return {k: (bool(v[i]) if v.dtype == bool else float(v[i])) for k, v in m.items()}


def compliance(sim: Sim, params, stiffness=(10.0, 100.0, 1000.0), duration=1.6):
    """The end-effector waits at c0 with K = 10, 100, 1000 N/m (critically damped) and no desired force."""
    sc, n = sim.scene, -np.asarray(params["initial"]["velocity"]) / np.linalg.norm(params["initial"]["velocity"])
    steps = int(round(duration / sc.timestep))
    refs = [scenes.compliance(sc, params, k, steps) for k in stiffness]
    tr = sim.play(refs, [params] * len(refs))
    m = metrics.evaluate(tr, sc.timestep, n, sc.half_size, *scenes.workspace(params))
    summary = {"stiffness": list(stiffness), "peak_force": m["peak_force"].tolist(),
               "impulse": m["impulse"].tolist(), "diverged": m["diverged"].tolist()}
    return summary, {"time": sim.time(steps), "force": tr.force}


def paper_contact(sim: Sim, aware, params, hold=0.5, duration=1.6):
    """(a) in a scene of the contact calibrated to the paper's impact (a Sim of contact "paper"): the
    compliance-only study and the impact-aware plan `aware` of task `params` played there.

    Returns (compliance summary with the scene's solref and the model's contact stiffness [N/m],
    compliance curves, `tracking` of the aware plan)."""
    summary, curves = compliance(sim, params, duration=duration)
    summary.update(solref=list(sim.scene.solref), contact_stiffness=sims.contact.PAPER_STIFFNESS)
    return summary, curves, tracking(sim, aware, params, hold)


def tracking(sim: Sim, plan, params, hold=0.5):
    """The plan of task `params` played in the sim's scene: its planned and measured peak force [N], whether
    contact was lost and the object halted, and the measured contact duration [s]."""
    sc = sim.scene
    steps = scenes.steps_for([plan], sc, hold)
    ref = scenes.reference(plan, sc, steps)
    tr = sim.play([ref], [params])
    row = _row(metrics.evaluate(tr, sc.timestep, plan.normal, sc.half_size, *scenes.workspace(params),
                                planned_force=ref.fn[None]), 0)
    return {"planned_peak_force": plan.peak_force, "measured_peak_force": row["peak_force"],
            "contact_lost": row["contact_lost"], "halted": row["halted"], "contact_duration": row["contact_duration"]}


def aware_vs_agnostic(sim: Sim, aware, params, hold=1.0, agnostic=None):
    """Play both `halt` plans in MJX; cross-check the aware one in MuJoCo's C engine.

    agnostic: (plan, params) of the impact-agnostic `halt` (baselines.agnostic_plan), planned here when not given.
    """
    agnostic, ag_params = baselines.agnostic_plan("halt") if agnostic is None else agnostic
    sc = sim.scene
    steps = scenes.steps_for([aware, agnostic], sc, hold)
    refs = [scenes.reference(p, sc, steps) for p in (aware, agnostic)]
    tr = sim.play(refs, [params, ag_params])
    m = metrics.evaluate(tr, sc.timestep, aware.normal, sc.half_size, *scenes.workspace(params),
                         planned_force=np.stack([r.fn for r in refs]))
    summary, curves = {}, {"time": sim.time(steps)}
    for i, (name, plan) in enumerate((("aware", aware), ("agnostic", agnostic))):
        row = _row(m, i)
        summary[name] = {"planned_peak_force": plan.peak_force, "measured_peak_force": row["peak_force"],
                         "contact_lost": row["contact_lost"], "halted": row["halted"],
                         "contact_duration": row["contact_duration"], "planned_contact_duration": plan.contact_duration,
                         "impulse": row["impulse"], "force_rms_error": row["force_rms_error"],
                         "diverged": row["diverged"], "plan_status": plan.status}
        curves[name] = {"force_plan": refs[i].fn.astype(np.float64), "force_measured": tr.force[i],
                        "pos_error": metrics.gap(Trace(*(a[i] for a in tr)), aware.normal, sc.half_size),
                        "object": tr.y[i] @ -aware.normal, "ee": tr.c[i] @ -aware.normal}
    summary["cross_check"] = cross_check(sc, refs[0], params, Trace(*(a[0] for a in tr)))
    return summary, curves


def cross_check(sc, ref, params, mjx_trace: Trace):
    """The same rollout in MuJoCo's C engine (float64) against MJX (float32)."""
    c = Trace(*(a[0] for a in Rollouts(sc, "c").play([ref], *scenes.initial_states(sc, [(params, 1.0)]))))
    dpos = max(np.abs(c.y - mjx_trace.y).max(), np.abs(c.c - mjx_trace.c).max())
    pc, pm = float(c.force.max()), float(mjx_trace.force.max())
    return {"max_position_difference": float(dpos), "peak_force_c": pc, "peak_force_mjx": pm,
            "peak_force_relative_difference": abs(pm - pc) / pc}


def halt_push(sim: Sim, workspaces=(1.0, 0.9, 0.8, 0.7), goals=(0.25, 0.35, 0.45), goal_at=0.25,
              workspace_at=1.0, hold=0.5):
    """α per stage and force profiles over workspace upper bounds (continuation from the widest) and goals."""
    planner, params = task_planner("halt_push", sim.robot)
    ws_plans, ws_params, x = [], [], None
    for hi in sorted(workspaces, reverse=True):
        p = scenario.set_path(scenario.set_path(params, "goal.position.1", goal_at), "robot.workspace_hi.1", hi)
        plan = planner.solve(p, x0=x)
        ws_plans.append(plan)
        ws_params.append(p)
        x = plan.x
    ws_plans, ws_params = ws_plans[::-1], ws_params[::-1]      # narrowest first
    goal_plans, goal_params, x = [], [], None
    for g in sorted(goals):
        p = scenario.set_path(scenario.set_path(params, "goal.position.1", g), "robot.workspace_hi.1", workspace_at)
        plan = planner.solve(p, x0=x)
        goal_plans.append(plan)
        goal_params.append(p)
        x = plan.x
    plans, plist = ws_plans + goal_plans, ws_params + goal_params
    sc = sim.scene
    steps = scenes.steps_for(plans, sc, hold)
    refs = [scenes.reference(p, sc, steps) for p in plans]
    tr = sim.play(refs, plist)
    m = metrics.evaluate(tr, sc.timestep, plans[0].normal, sc.half_size, *scenes.workspace(plist[0]),
                         planned_force=np.stack([r.fn for r in refs]))
    rows = [(plan, _row(m, i), tr.y[i, int(round(plan.time[-1] / sc.timestep)) - 1] @ -plan.normal)
            for i, plan in enumerate(plans)]

    def table(sel, key, values):
        part = [rows[i] for i in sel]
        return {key: list(values), "alpha_deformation": [r[0].alpha[-1] for r in part],
                "alpha_restitution": [r[0].alpha[1] for r in part],
                "contact_duration": [r[0].contact_duration for r in part],
                "peak_force": [r[0].peak_force for r in part],
                "measured_peak_force": [r[1]["peak_force"] for r in part],
                "object_position_at_plan_end": [float(r[2]) for r in part],
                "diverged": [r[1]["diverged"] for r in part],
                "status": [r[0].status for r in part]}

    nw = len(ws_plans)
    summary = {"halt_push": table(range(nw), "workspace", sorted(workspaces)),
               "halt_push_goal": table(range(nw, len(plans)), "desired_position", sorted(goals))}
    curves = {"time": sim.time(steps), "plans": plans, "measured": tr.force, "nw": nw}
    return summary, curves
