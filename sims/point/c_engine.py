"""The same scene and controller in MuJoCo's C engine: one rollout, to cross-check MJX."""
from __future__ import annotations

import functools

import mujoco
import numpy as np

from sims import controller, friction
from sims.controller import Reference, control
from sims.point.scene import Scene
from sims.trace import Trace


def contact_normal_force(d, normal):
    """n·f on the object from MuJoCo's contact solution (0 when the pair is apart)."""
    if d.ncon == 0:
        return 0.0
    return float(d.efc_force[d.contact.efc_address[0]] * (d.contact.frame[0, :3] @ normal))


@functools.lru_cache(maxsize=8)
def _model(scene: Scene) -> mujoco.MjModel:
    return scene.model()


def run_one(scene: Scene, ref: Reference, qpos0, qvel0, playback="time", record=None) -> Trace:
    """One rollout of a Reference (no batch axis) in float64, played as `playback` (controller.PLAYBACKS).

    record: a dict that receives "qpos" (T, nq), the joint positions after each step (for replays).
    An arm scene (sims.arm.ArmScene) runs the arm's loop (sims.arm_rollout.run_one), same signature.
    """
    if scene.robot == "arm":
        from sims.arm import rollout as arm_rollout
        return arm_rollout.run_one(scene, ref, qpos0, qvel0, playback, record)
    m = _model(scene)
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
        row = controller.row_at(np, ref, clock, k * dt, dt)
        d.ctrl[:] = control(np, row, d.qpos[nu:] + r * n, d.qvel[nu:], clock.latched, scene.ee_mass)
        if scene.rolling_friction > 0:
            d.qfrc_applied[:nu] = friction.force(np, d.qvel[:nu], scene.rolling_friction, scene.object_mass)
        mujoco.mj_step(m, d)
        force[k] = contact_normal_force(d, n)
        y[k], yd[k], c[k], cd[k] = d.qpos[:nu], d.qvel[:nu], d.qpos[nu:] + r * n, d.qvel[nu:]
        if qpos is not None:
            qpos[k] = d.qpos
        clock = controller.latch(np, playback, ref, clock, (k + 1) * dt, c[k], force[k], dt)
    if record is not None:
        record["qpos"] = qpos
    return Trace(y, yd, c, cd, force)
