"""The point scene and its controller in MuJoCo's C engine, one rollout at a time in float64 (a cross-check of MJX)."""
from __future__ import annotations

import mujoco
import numpy as np

from sims import controller, engines, friction
from sims.controller import Reference, control
from sims.trace import Trace, c_normal_force


def run_one(scene, ref: Reference, qpos0, qvel0, playback="time", record=None) -> Trace:
    """One rollout of a sims.point.scene.Scene: a Reference (no batch axis) from qpos0 (nq,), qvel0 (nv,), played
    as `playback` (controller.PLAYBACKS); the Trace (T, …), rows after each step.  record: a dict that
    receives "qpos" (T, nq), the joint positions after each step (for replays)."""
    m = engines.model(scene)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos0, qvel0
    nu, r, dt = scene.dim, scene.tip_radius, scene.timestep
    n = ref.normal.astype(np.float64)
    ref = ref._replace(normal=n)
    steps = len(ref.fn)
    y, yd, c, cd = (np.zeros((steps, nu)) for _ in range(4))
    force = np.zeros(steps)
    clock = controller.start_clock(np, nu)
    y_start = np.array(d.qpos[:nu])
    qpos = np.zeros((steps, m.nq)) if record is not None else None
    for k in range(steps):
        clock = controller.sense(np, playback, ref, clock, k, dt, -n @ (d.qpos[:nu] - y_start))
        row = controller.row_at(np, ref, clock, k * dt, dt, coast=playback == "touch")
        d.ctrl[:] = control(np, row, d.qpos[nu:] + r * n, d.qvel[nu:], clock.latched, scene.ee_mass)
        if scene.rolling_friction > 0:
            d.qfrc_applied[:nu] = friction.force(np, d.qvel[:nu], scene.rolling_friction, scene.object_mass)
        mujoco.mj_step(m, d)
        force[k] = c_normal_force(d, n)
        y[k], yd[k], c[k], cd[k] = d.qpos[:nu], d.qvel[:nu], d.qpos[nu:] + r * n, d.qvel[nu:]
        if qpos is not None:
            qpos[k] = d.qpos
        clock = controller.latch(np, playback, ref, clock, (k + 1) * dt, c[k], force[k], dt)
    if record is not None:
        record["qpos"] = qpos
    return Trace(y, yd, c, cd, force)


make_rollout = engines.serial(run_one)
