"""The arm scene in MuJoCo's C engine, one rollout at a time in float64: the loop of sims.arm.mjx_engine, step by step.

A Trace row k is the state at the start of step k (time k·timestep) with the contact force MuJoCo
solved over that step; ċ is the finite difference of c. The scene is a sims.arm.scene.ArmScene.
"""
from __future__ import annotations

import mujoco
import numpy as np

from sims import controller, engines, friction
from sims.arm.controller import ArmReference, row_at, sensed_force, ticks, torque
from sims.arm.lwr import NQ_OBJECT
from sims.trace import Trace, c_normal_force


def tick(m, d, scene, ref: ArmReference, clock, k, playback, y_start, sense, work, latch_on_sensor=True):
    """One control tick at step k in the C engine: MuJoCo's forward pass, the tool's sensor read when `sense`
    (100 Hz) and the latch on it (if latch_on_sensor), the playback clock, the torques into d.ctrl (held until
    the next tick).

    work: (jacp, jacr, M, J̇p, J̇r) buffers (`work_buffers`). Returns (clock, the sensed n·f or None)."""
    jacp, jacr, M, jdp, jdr = work
    site, n, dt = m.site("ft").id, ref.normal, scene.timestep
    mujoco.mj_forward(m, d)
    rot, tip = d.site_xmat[site].reshape(3, 3), d.site_xpos[site] + scene.tip_radius * n
    fs = None
    if sense:
        fs = sensed_force(np, rot, d.sensordata[:3], d.sensordata[3:6], n)
        if latch_on_sensor:
            clock = controller.latch(np, playback, ref, clock, k * dt, tip, fs, dt)
    clock = controller.sense(np, playback, ref, clock, k, dt, -n @ (d.qpos[:NQ_OBJECT] - y_start))
    row = row_at(np, ref, clock, k * dt, dt, coast=playback == "touch", ahead=playback != "progress")
    coasting = playback == "touch" and bool(controller.coasting(np, ref, clock, k * dt, dt))
    mujoco.mj_jacSite(m, d, jacp, jacr, site)
    mujoco.mj_jacDot(m, d, jdp, jdr, d.site_xpos[site], m.site_bodyid[site])
    mujoco.mj_fullM(m, d, M)
    qd = d.qvel[NQ_OBJECT:]
    tip_bias = np.concatenate([jdp[:, NQ_OBJECT:] @ qd, jdr[:, NQ_OBJECT:] @ qd])
    d.ctrl[:] = torque(np, row, tip, jacp[:, NQ_OBJECT:], jacr[:, NQ_OBJECT:], tip_bias, rot[:, 2], d.qpos[NQ_OBJECT:],
                       qd, d.qfrc_bias[NQ_OBJECT:], M[NQ_OBJECT:, NQ_OBJECT:], clock.latched, coasting)
    return clock, fs


def apply_friction(scene, d):
    """The object's rolling friction (sims.friction) on its slide joints, before a C-engine step."""
    if scene.rolling_friction > 0:
        d.qfrc_applied[:NQ_OBJECT] = friction.force(np, d.qvel[:NQ_OBJECT], scene.rolling_friction, scene.object_mass)


def work_buffers(m):
    """(jacp (3, nv), jacr (3, nv), M (nv, nv), their time derivatives J̇p, J̇r (3, nv)): the buffers `tick` fills."""
    return np.zeros((3, m.nv)), np.zeros((3, m.nv)), np.zeros((m.nv, m.nv)), np.zeros((3, m.nv)), np.zeros((3, m.nv))


def run_one(scene, ref: ArmReference, qpos0, qvel0, playback="time", record=None) -> Trace:
    """One rollout of an ArmReference from qpos0 (nq,), qvel0 (nv,), played as `playback`: the Trace (T, …).

    record: a dict that receives "sensed", rows (time, sensed n·f, solved n·f) at each sensor read (for checks),
    and "qpos" (T, nq), the joint positions after each step (for replays)."""
    m = engines.model(scene)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos0, qvel0
    site, r, dt = m.site("ft").id, scene.tip_radius, scene.timestep
    per, every = ticks(dt)
    n = np.asarray(ref.normal, np.float64)
    ref = ref._replace(normal=n)
    steps = len(ref.fn)
    y, yd, c = (np.zeros((steps, NQ_OBJECT)) for _ in range(3))
    force = np.zeros(steps)
    work = work_buffers(m)
    clock = controller.start_clock(np, 3)
    y_start = np.array(d.qpos[:NQ_OBJECT])
    sensed = []
    qpos = np.zeros((steps, m.nq)) if record is not None else None
    for k in range(steps):
        if k % per == 0:
            clock, fs = tick(m, d, scene, ref, clock, k, playback, y_start, (k // per) % every == 0, work)
            if fs is not None:
                sensed.append((k * dt, fs, c_normal_force(d, n)))
        y[k], yd[k] = d.qpos[:NQ_OBJECT], d.qvel[:NQ_OBJECT]
        apply_friction(scene, d)
        mujoco.mj_step(m, d)
        c[k], force[k] = d.site_xpos[site] + r * n, c_normal_force(d, n)
        if qpos is not None:
            qpos[k] = d.qpos
    if record is not None:
        record["sensed"], record["qpos"] = np.array(sensed), qpos
    return Trace(y, yd, c, np.gradient(c, dt, axis=0), force)


make_rollout = engines.serial(run_one)
