"""The arm scene's batched MJX rollouts, in float32: the arm's control loop (sims.arm.controller) scanned tick by tick.

Every control tick (sims.arm.controller.CONTROL_PERIOD) MuJoCo's forward pass gives the state,
the tip Jacobians, qfrc_bias, the mass matrix and the sensors; every other tick (100 Hz) the
tool's force sensor is read and may latch contact; the playback clock, the reference row and the
torques follow, held over the tick's physics steps. A Trace row k is the state at the start of
step k (time k·timestep) with the contact force MuJoCo solved over that step; ċ is the finite
difference of c. Same Trace, same metrics as the point scene. The scene is a sims.arm.scene.ArmScene.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from sims import controller, engines, friction
from sims.arm.controller import ArmReference, row_at, sensed_force, ticks, torque
from sims.arm.lwr import NQ_OBJECT
from sims.quiet_mjx import jac_dot, mjx
from sims.trace import Trace, f32, mjx_normal_force


def tick(mx, m, scene, playback, ref: ArmReference, d, clock, j, y_start, latch_on_sensor=True):
    """One control tick j in MJX: the forward pass, the tool's sensor read every other tick (100 Hz) and the
    latch on it (if latch_on_sensor), the playback clock, the torques into d.ctrl. Returns (d, clock, the sensed
    n·f, read or not)."""
    site, body = m.site("ft").id, m.body("tip").id
    per, every = ticks(scene.timestep)
    n, dt, k = ref.normal, scene.timestep, j * per
    d = mjx.forward(mx, d)
    rot = d.site_xmat[site]
    c = d.site_xpos[site] + scene.tip_radius * n
    fs = sensed_force(jnp, rot, d.sensordata[:3], d.sensordata[3:6], n)
    read = j % every == 0
    if latch_on_sensor:
        clock = controller.latch(jnp, playback, ref, clock, k * dt, c, jnp.where(read, fs, 0.0), dt)
    clock = controller.sense(jnp, playback, ref, clock, k, dt, -n @ (d.qpos[:NQ_OBJECT] - y_start))
    row = row_at(jnp, ref, clock, k * dt, dt, coast=playback == "touch", ahead=playback != "progress")
    coasting = controller.coasting(jnp, ref, clock, k * dt, dt) if playback == "touch" else False
    jacp, jacr = mjx.jac(mx, d, d.site_xpos[site], body)
    jdp, jdr = jac_dot(mx, d, d.site_xpos[site], body)
    qd = d.qvel[NQ_OBJECT:]
    tip_bias = jnp.concatenate([jdp[NQ_OBJECT:].T @ qd, jdr[NQ_OBJECT:].T @ qd])
    tau = torque(jnp, row, c, jacp[NQ_OBJECT:].T, jacr[NQ_OBJECT:].T, tip_bias, rot[:, 2], d.qpos[NQ_OBJECT:], qd,
                 d.qfrc_bias[NQ_OBJECT:], mjx.full_m(mx, d)[NQ_OBJECT:, NQ_OBJECT:], clock.latched, coasting)
    return d.replace(ctrl=tau.astype(jnp.float32)), f32(clock), fs, read


def with_friction(scene, d):
    """The object's rolling friction (sims.friction) on its slide joints, before an MJX step."""
    if scene.rolling_friction <= 0:
        return d
    fr = friction.force(jnp, d.qvel[:NQ_OBJECT], scene.rolling_friction, scene.object_mass)
    return d.replace(qfrc_applied=d.qfrc_applied.at[:NQ_OBJECT].set(fr.astype(jnp.float32)))


def make_rollout(scene, playback="time", batch=None):
    """A jitted function (ArmReference batch, qpos0 (B, nq), qvel0 (B, nv)) → Trace batch, played as `playback`.

    batch maps the one-rollout function over the batch: `jax.vmap` (None), or a map sharded over devices."""
    m = engines.model(scene)
    with jax.enable_x64(False):
        mx = f32(mjx.put_model(m))
    site = m.site("ft").id
    r, dt = scene.tip_radius, scene.timestep
    per, _ = ticks(dt)

    def one(ref: ArmReference, qpos0, qvel0):
        n = ref.normal
        d0 = f32(mjx.make_data(mx)).replace(qpos=qpos0, qvel=qvel0)

        def control_tick(carry, j):
            d, clock = carry
            d, clock, _, _ = tick(mx, m, scene, playback, ref, d, clock, j, qpos0[:NQ_OBJECT])

            def physics(d, _):
                y, yd = d.qpos[:NQ_OBJECT], d.qvel[:NQ_OBJECT]
                d = mjx.step(mx, with_friction(scene, d))
                return d, (y, yd, d.site_xpos[site] + r * n, mjx_normal_force(d, n))

            d, rows = jax.lax.scan(physics, d, None, length=per)
            return (d, clock), rows

        steps = ref.fn.shape[0]
        clock0 = f32(controller.start_clock(jnp, 3))
        _, (y, yd, c, f) = jax.lax.scan(control_tick, (d0, clock0), jnp.arange(-(-steps // per)))
        y, yd, c, f = (a.reshape(-1, *a.shape[2:])[:steps] for a in (y, yd, c, f))
        return Trace(y, yd, c, jnp.gradient(c, dt, axis=0), f)

    batched = jax.jit((batch or jax.vmap)(one))

    def rollout(refs: ArmReference, qpos0, qvel0) -> Trace:
        with jax.enable_x64(False):
            return batched(jax.tree.map(lambda a: jnp.asarray(a, jnp.float32), refs),
                           jnp.asarray(qpos0, jnp.float32), jnp.asarray(qvel0, jnp.float32))

    return rollout
