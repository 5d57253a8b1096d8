"""The bridge from a Plan to `sims`: the scene (floating end-effector or arm), initial state, workspace and
reference as plain arrays."""
from __future__ import annotations

import math

import numpy as np

from jaxto.problem.scenario import ScenarioError
from sims import controller
from sims.point.scene import Scene

ROBOTS = ("floating", "arm")


def scene(plan, params, robot="floating", **kw):
    """The scene a plan is played in: the floating end-effector (sims.scene) or the 7-joint arm (sims.arm).

    Both take the same references, initial states, rollouts and metrics (sims.arm's docstring), so a
    study switches robot with this one argument.
    """
    if robot not in ROBOTS:
        raise ScenarioError(f"--robot: one of {ROBOTS} (got {robot!r})")
    kind = Scene
    if robot == "arm":
        from sims.arm.scene import ArmScene
        if len(plan.normal) != 3:
            raise ScenarioError(f"--robot arm: needs dimension = 3 (got {len(plan.normal)})")
        kind = ArmScene
    return kind(dim=len(plan.normal), object_mass=plan.mass, half_size=float(params["object"]["half_size"]), **kw)


def initial_state(sc: Scene, params, velocity_scale=1.0):
    """(qpos, qvel) of the task; velocity_scale multiplies the object's true initial velocity."""
    i = params["initial"]
    n = -np.asarray(i["velocity"]) / np.linalg.norm(np.asarray(i["velocity"]))
    return sc.initial_state(np.asarray(i["position"]), velocity_scale * np.asarray(i["velocity"]),
                            np.asarray(i["ee_position"]), n)


def workspace(params):
    return np.asarray(params["robot"]["workspace_lo"]), np.asarray(params["robot"]["workspace_hi"])


def steps_for(plans, sc: Scene, hold=1.0) -> int:
    """Physics steps covering the longest plan and `hold` seconds after it."""
    return int(math.ceil((max(p.time[-1] for p in plans) + hold) / sc.timestep))


def reference(plan, sc: Scene, steps, start=0.0) -> controller.Reference:
    """The plan's Reference, with its contact time and planned object speed (for the playbacks).

    start: the time (a multiple of the timestep) at which the plan's clock starts; rows before it
    hold the plan's first knot."""
    n = plan.normal
    ref = controller.playback(plan.time + start, plan.traj["c"], plan.traj["cd"],
                              plan.traj["f"] @ n, plan.traj["fd"] @ n, plan.stiffness, n, plan.mass,
                              sc.timestep, steps, ee_mass=sc.ee_mass)
    ref = ref._replace(contact_time=np.float32(plan.contact_start + start), speed=np.float32(-plan.traj["yd"][0] @ n))
    return sc.adapt(ref)


def compliance(sc, params, stiffness, steps):
    """The compliance-only reference of the task (waits at c0, K = stiffness) for the scene's robot."""
    v = np.asarray(params["initial"]["velocity"])
    return sc.adapt(controller.compliance(np.asarray(params["initial"]["ee_position"]), stiffness, sc.object_mass,
                                          -v / np.linalg.norm(v), steps))
