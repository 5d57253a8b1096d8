"""A rigid-model plan (planar yaw) into `sims.rigid_scene` as plain arrays: its scene and its replay."""
from __future__ import annotations

import numpy as np

from jaxto.problem import physics, surfaces
from sims.rigid import scene as rigid_scene


def scene(plan, params) -> rigid_scene.RigidScene:
    """The scene matching the plan's object: mass, J_z, half-size, shape (a spline as its sampled outline)."""
    obj = params["object"]
    outline = ()
    if plan.structure.body.shape == "spline":
        pts = np.asarray(obj["points"], float)
        u = np.arange(len(pts) * 16) / 16.0
        outline = tuple(map(tuple, np.asarray(surfaces.spline_eval(pts, u)[0])))
    return rigid_scene.RigidScene(shape=plan.structure.body.shape, object_mass=float(obj["mass"]),
                                  inertia=float(np.asarray(obj["inertia"])[-1]), half_size=float(obj["half_size"]),
                                  outline=outline, friction=physics.MU_CONTACT)


def replay(plan, params, engine, hold=0.2):
    """(scene, (q, q̇, gap)): the replay of a converged planar-yaw rigid plan by `engine` ("c" or "mjx")."""
    sc = scene(plan, params)
    tr = plan.traj
    steps = int((plan.time[-1] + hold) / sc.timestep)
    ref = rigid_scene.reference(plan.time, tr["c"][:, :2], tr["cd"][:, :2], tr["f"][:, :2], plan.normals[:, :2],
                                sc.timestep, steps)
    q0, v0 = rigid_scene.initial_state(tr["y"][0, :2], tr["yd"][0, :2], tr["th"][0, -1], tr["om"][0, -1],
                                       tr["c"][0, :2], plan.normals[0, :2], sc.tip_radius)
    run = rigid_scene.run_mjx if engine == "mjx" else rigid_scene.run_c
    return sc, run(sc, ref, q0, v0)
