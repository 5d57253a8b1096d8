"""The bridge from a task and its plan to `sims`: the scene, initial states, workspace and references as plain arrays.

One builder for every study: `scene` makes the scene of a robot named in sims.robots ("point",
alias "floating"; "arm") from the task's parameters, and `task` the task a study plans for that
robot (the scenario within the robot's stiffness limit); `rigid_scene` and `rigid_replay` make the
rotating object's scene (sims.rigid) of a rigid-model plan and replay the plan in it.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

import sims.contact
import sims.rigid.scene
import sims.robots
from jaxto.problem import physics, scenario, surfaces
from jaxto.problem.scenario import ScenarioError
from sims import controller


def scene_class(robot):
    """The scene class of a robot name (sims.robots); ScenarioError naming --robot otherwise."""
    try:
        return sims.robots.scene_class(robot)
    except ValueError:
        raise ScenarioError(f"--robot: one of {sorted(sims.robots.NAMES)} (got {robot!r})") from None


def scene(params, robot="point", contact="rigid", **kw):
    """The scene a task is played in on `robot`: the object's mass and half-size from params, the dimension
    of its initial velocity; contact: the tip–object contact model (sims.contact.CONTACTS: "rigid", the
    scenes' default, or "paper", calibrated to the paper's compliance-only impact), which sets the
    scene's solref; kw: the scene's other fields (e.g. rolling_friction).

    Every robot's scene takes the same references, initial states, rollouts (sims.engines) and
    metrics, so a study switches robot with this one argument. ScenarioError naming --robot for an
    unknown robot or a dimension the robot lacks."""
    kind = scene_class(robot)
    dim = len(params["initial"]["velocity"])
    if dim not in kind.dimensions:
        raise ScenarioError(f"--robot {robot}: needs dimension = {' or '.join(map(str, kind.dimensions))} (got {dim})")
    sc = kind(dim=dim, object_mass=float(np.asarray(params["object"]["mass"])),
              half_size=float(params["object"]["half_size"]), **kw)
    if contact == "rigid":
        return sc
    return dataclasses.replace(sc, solref=sims.contact.solref(contact, sc.object_mass, sc.ee_mass))


def task(source, robot="point"):
    """(Structure, params) of a scenario file or built-in name as a study plans it for `robot` (`limited`)."""
    return limited(*scenario.load(source), robot)


def limited(structure, params, robot="point"):
    """(structure, params) within the robot's stiffness limit: robot.max_stiffness from the scene's
    `max_stiffness` over the tip points `workspace_line` (sims.arm.scene.ArmScene), unless the scenario
    gives its own or the robot has none (the point end-effector: unchanged). ScenarioError naming --robot
    when the arm reaches none of those points."""
    if structure.stiffness_limit:
        return structure, params
    sc = scene(params, robot)
    n = physics.direction_against(np.asarray(params["initial"]["velocity"], float))
    try:
        limit = sc.max_stiffness(n, workspace_line(params))
    except ValueError as e:
        raise ScenarioError(f"--robot {robot}: {e}") from None
    return (structure, params) if limit is None else scenario.with_stiffness_limit(structure, params, limit)


def workspace_line(params, count=17):
    """(count, ν) points of the line through the end-effector's start c0 along the contact normal n, across
    the workspace box: where the end-effector halts and pushes the object."""
    lo, hi = workspace(params)
    c0 = np.asarray(params["initial"]["ee_position"], float)
    n = physics.direction_against(np.asarray(params["initial"]["velocity"], float))
    along = np.abs(n) > 1e-12
    ends = np.stack([(lo - c0)[along] / n[along], (hi - c0)[along] / n[along]])
    s = np.linspace(ends.min(0).max(), ends.max(0).min(), count)
    return c0 + s[:, None] * n


def initial_state(sc, params, velocity_scale=1.0):
    """(qpos, qvel) of the task; velocity_scale multiplies the object's true initial velocity."""
    i = params["initial"]
    n = -np.asarray(i["velocity"]) / np.linalg.norm(np.asarray(i["velocity"]))
    return sc.initial_state(np.asarray(i["position"]), velocity_scale * np.asarray(i["velocity"]),
                            np.asarray(i["ee_position"]), n)


def initial_states(sc, tasks):
    """(qpos0 (B, nq), qvel0 (B, nv)) of B tasks, each (params, velocity_scale) as in `initial_state`."""
    q0, v0 = zip(*(initial_state(sc, p, s) for p, s in tasks))
    return np.stack(q0), np.stack(v0)


def workspace(params):
    """(lo, hi): the task's workspace box of the end-effector."""
    return np.asarray(params["robot"]["workspace_lo"]), np.asarray(params["robot"]["workspace_hi"])


def steps_for(plans, sc, hold=1.0) -> int:
    """Physics steps covering the longest plan and `hold` seconds after it."""
    return int(math.ceil((max(p.time[-1] for p in plans) + hold) / sc.timestep))


def reference(plan, sc, steps, start=0.0, adapt=True) -> controller.Reference:
    """The plan's Reference, with its contact time, planned object speed and the planned object's acceleration
    over the last free step (its coast: the rolling friction), for the playbacks.

    start: the time (a multiple of the timestep) at which the plan's clock starts; rows before it
    hold the plan's first knot. adapt: the scene's reference (`sc.adapt`: the arm's joint rows); False: the
    Cartesian one (for a caller that streams and splices it before adapting)."""
    n = plan.normal
    ref = controller.playback(plan.time + start, plan.traj["c"], plan.traj["cd"],
                              plan.traj["f"] @ n, plan.traj["fd"] @ n, plan.stiffness, n, plan.mass,
                              sc.timestep, steps, ee_mass=sc.ee_mass)
    i = max(int(np.argmax(plan.in_contact)), 1)
    coast = (plan.traj["yd"][i] - plan.traj["yd"][i - 1]) / (plan.time[i] - plan.time[i - 1])
    ref = ref._replace(contact_time=np.float32(plan.contact_start + start), speed=np.float32(-plan.traj["yd"][0] @ n),
                       coast=np.asarray(coast, np.float32))
    return sc.adapt(ref) if adapt else ref


def compliance(sc, params, stiffness, steps):
    """The compliance-only reference of the task (waits at c0, K = stiffness) for the scene's robot."""
    v = np.asarray(params["initial"]["velocity"])
    return sc.adapt(controller.compliance(np.asarray(params["initial"]["ee_position"]), stiffness, sc.object_mass,
                                          -v / np.linalg.norm(v), steps))


def rigid_scene(plan, params) -> sims.rigid.scene.RigidScene:
    """The rotating object's scene of a rigid-model plan: mass, J_z, half-size, shape (a spline as its sampled outline)."""
    obj = params["object"]
    outline = ()
    if plan.structure.body.shape == "spline":
        pts = np.asarray(obj["points"], float)
        u = np.arange(len(pts) * 16) / 16.0
        outline = tuple(map(tuple, np.asarray(surfaces.spline_eval(pts, u)[0])))
    return sims.rigid.scene.RigidScene(shape=plan.structure.body.shape, object_mass=float(obj["mass"]),
                                       inertia=float(np.asarray(obj["inertia"])[-1]),
                                       half_size=float(obj["half_size"]), outline=outline, friction=physics.MU_CONTACT)


def rigid_setup(plan, params, hold=0.2):
    """(scene, reference, qpos0, qvel0) of a converged planar-yaw rigid plan, played for its duration and `hold` s
    more (sims.rigid.scene: `reference`'s arrays, `initial_state`)."""
    sc = rigid_scene(plan, params)
    tr = plan.traj
    steps = int((plan.time[-1] + hold) / sc.timestep)
    ref = sims.rigid.scene.reference(plan.time, tr["c"][:, :2], tr["cd"][:, :2], tr["f"][:, :2], plan.normals[:, :2],
                                     sc.timestep, steps)
    q0, v0 = sims.rigid.scene.initial_state(tr["y"][0, :2], tr["yd"][0, :2], tr["th"][0, -1], tr["om"][0, -1],
                                            tr["c"][0, :2], plan.normals[0, :2], sc.tip_radius)
    return sc, ref, q0, v0


def rigid_replay(plan, params, engine, hold=0.2):
    """(scene, (q, q̇, gap)): the replay of a converged planar-yaw rigid plan in `engine` (sims.rigid.scene.REPLAYS)."""
    sc, ref, q0, v0 = rigid_setup(plan, params, hold)
    return sc, sims.rigid.scene.replay(sc, engine, ref, q0, v0)
