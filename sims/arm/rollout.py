"""Rollouts of the arm scene: batched in MJX (`make_rollout`) and one at a time in MuJoCo's C engine (`run_one`).

Both engines run the same loop: every control tick (sims.arm_controller.CONTROL_PERIOD) MuJoCo's
forward pass gives the state, the tip Jacobians, qfrc_bias, the mass matrix and the sensors; every
other tick (100 Hz) the tool's force sensor is read and may latch contact; the playback clock,
the reference row and the torques follow, held over the tick's physics steps. A Trace row k is
the state at the start of step k (time k·timestep) with the contact force MuJoCo solved over that
step; ċ is the finite difference of c. Same Trace, same metrics as the floating end-effector.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from sims import controller, friction
from sims.arm import controller as arm_controller
from sims.arm import scene as arm
from sims.arm.controller import CONTROL_PERIOD, ArmReference
from sims.point import c_engine
from sims.trace import Trace, contact_normal_force, f32

NO = arm.NQ_OBJECT


def _ticks(scene):
    per = int(round(CONTROL_PERIOD / scene.timestep))
    return per, int(round(controller.SENSING_PERIOD / CONTROL_PERIOD))


@functools.lru_cache(maxsize=8)
def _model(scene) -> mujoco.MjModel:
    return scene.model()


def mjx_tick(mx, m, scene, playback, ref: ArmReference, d, clock, j, y_start):
    """One control tick j in MJX: the forward pass, the tool's sensor read every other tick (100 Hz) and the
    latch, the playback clock, the torques into d.ctrl. Returns (d, clock, the sensed n·f, read or not)."""
    site, body = m.site("ft").id, m.body("tip").id
    per, every = _ticks(scene)
    n, dt, k = ref.normal, scene.timestep, j * per
    d = mjx.forward(mx, d)
    rot = d.site_xmat[site]
    c = d.site_xpos[site] + scene.tip_radius * n
    fs = arm_controller.sensed_force(jnp, rot, d.sensordata[:3], d.sensordata[3:6], n)
    read = j % every == 0
    clock = controller.latch(jnp, playback, ref, clock, k * dt, c, jnp.where(read, fs, 0.0), dt)
    clock = controller.sense(jnp, playback, ref, clock, k, dt, -n @ (d.qpos[:NO] - y_start))
    row = arm_controller.row_at(jnp, ref, clock, k * dt, dt)
    jacp, jacr = mjx.jac(mx, d, d.site_xpos[site], body)
    tau = arm_controller.torque(jnp, row, c, jacp[NO:].T, jacr[NO:].T, rot[:, 2], d.qpos[NO:], d.qvel[NO:],
                                d.qfrc_bias[NO:], mjx.full_m(mx, d)[NO:, NO:], clock.latched)
    return d.replace(ctrl=tau.astype(jnp.float32)), f32(clock), fs, read


def mjx_friction(scene, d):
    """The object's rolling friction (sims.friction) on its slide joints, before an MJX step."""
    if scene.rolling_friction <= 0:
        return d
    fr = friction.force(jnp, d.qvel[:NO], scene.rolling_friction, scene.object_mass)
    return d.replace(qfrc_applied=d.qfrc_applied.at[:NO].set(fr.astype(jnp.float32)))


def make_rollout(scene, playback="time", batch=jax.vmap):
    """A jitted function (ArmReference batch, qpos0 (B, nq), qvel0 (B, nv)) → Trace batch, played as `playback`."""
    m = _model(scene)
    with jax.enable_x64(False):
        mx = f32(mjx.put_model(m))
    site = m.site("ft").id
    r, dt = scene.tip_radius, scene.timestep
    per, _ = _ticks(scene)

    def one(ref: ArmReference, qpos0, qvel0):
        n = ref.normal
        d0 = f32(mjx.make_data(mx)).replace(qpos=qpos0, qvel=qvel0)

        def tick(carry, j):
            d, clock = carry
            d, clock, _, _ = mjx_tick(mx, m, scene, playback, ref, d, clock, j, qpos0[:NO])

            def physics(d, _):
                y, yd = d.qpos[:NO], d.qvel[:NO]
                d = mjx.step(mx, mjx_friction(scene, d))
                return d, (y, yd, d.site_xpos[site] + r * n, contact_normal_force(d, n))

            d, rows = jax.lax.scan(physics, d, None, length=per)
            return (d, clock), rows

        steps = ref.fn.shape[0]
        clock0 = f32(controller.start_clock(jnp, 3))
        _, (y, yd, c, f) = jax.lax.scan(tick, (d0, clock0), jnp.arange(-(-steps // per)))
        y, yd, c, f = (a.reshape(-1, *a.shape[2:])[:steps] for a in (y, yd, c, f))
        return Trace(y, yd, c, jnp.gradient(c, dt, axis=0), f)

    batched = jax.jit(batch(one))

    def rollout(refs: ArmReference, qpos0, qvel0) -> Trace:
        with jax.enable_x64(False):
            return batched(jax.tree.map(lambda a: jnp.asarray(a, jnp.float32), refs),
                           jnp.asarray(qpos0, jnp.float32), jnp.asarray(qvel0, jnp.float32))

    return rollout


def c_tick(m, d, scene, ref: ArmReference, clock, k, playback, y_start, sense, work):
    """One control tick at step k in the C engine: MuJoCo's forward pass, the tool's sensor read when `sense`
    (100 Hz) and the latch, the playback clock, the torques into d.ctrl (held until the next tick).

    work: (jacp, jacr, M) buffers. Returns (clock, the sensed n·f or None)."""
    jacp, jacr, M = work
    site, n, dt = m.site("ft").id, ref.normal, scene.timestep
    mujoco.mj_forward(m, d)
    rot, tip = d.site_xmat[site].reshape(3, 3), d.site_xpos[site] + scene.tip_radius * n
    fs = None
    if sense:
        fs = arm_controller.sensed_force(np, rot, d.sensordata[:3], d.sensordata[3:6], n)
        clock = controller.latch(np, playback, ref, clock, k * dt, tip, fs, dt)
    clock = controller.sense(np, playback, ref, clock, k, dt, -n @ (d.qpos[:NO] - y_start))
    row = arm_controller.row_at(np, ref, clock, k * dt, dt)
    mujoco.mj_jacSite(m, d, jacp, jacr, site)
    mujoco.mj_fullM(m, d, M)
    d.ctrl[:] = arm_controller.torque(np, row, tip, jacp[:, NO:], jacr[:, NO:], rot[:, 2], d.qpos[NO:],
                                      d.qvel[NO:], d.qfrc_bias[NO:], M[NO:, NO:], clock.latched)
    return clock, fs


def apply_friction(scene, d):
    """The object's rolling friction (sims.friction) on its slide joints, before a C-engine step."""
    if scene.rolling_friction > 0:
        d.qfrc_applied[:NO] = friction.force(np, d.qvel[:NO], scene.rolling_friction, scene.object_mass)


def work_buffers(m):
    return np.zeros((3, m.nv)), np.zeros((3, m.nv)), np.zeros((m.nv, m.nv))


def run_one(scene, ref: ArmReference, qpos0, qvel0, playback="time", record=None) -> Trace:
    """One rollout in float64. record: a dict that receives "sensed", the sensed force and tick times (for checks),
    and "qpos" (T, nq), the joint positions after each step (for replays)."""
    m = _model(scene)
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos0, qvel0
    site, r, dt = m.site("ft").id, scene.tip_radius, scene.timestep
    per, every = _ticks(scene)
    n = np.asarray(ref.normal, np.float64)
    ref = ref._replace(normal=n)
    steps = len(ref.fn)
    y, yd, c = (np.zeros((steps, NO)) for _ in range(3))
    force = np.zeros(steps)
    work = work_buffers(m)
    clock = controller.start_clock(np, 3)
    y_start = np.array(d.qpos[:NO])
    sensed = []
    qpos = np.zeros((steps, m.nq)) if record is not None else None
    for k in range(steps):
        if k % per == 0:
            clock, fs = c_tick(m, d, scene, ref, clock, k, playback, y_start, (k // per) % every == 0, work)
            if fs is not None:
                sensed.append((k * dt, fs, c_engine.contact_normal_force(d, n)))
        y[k], yd[k] = d.qpos[:NO], d.qvel[:NO]
        apply_friction(scene, d)
        mujoco.mj_step(m, d)
        c[k], force[k] = d.site_xpos[site] + r * n, c_engine.contact_normal_force(d, n)
        if qpos is not None:
            qpos[k] = d.qpos
    if record is not None:
        record["sensed"], record["qpos"] = np.array(sensed), qpos
    return Trace(y, yd, c, np.gradient(c, dt, axis=0), force)
