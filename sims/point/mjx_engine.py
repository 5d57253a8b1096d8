"""The point scene's batched MJX rollouts: `lax.scan` over `mjx.step`, `vmap` over initial states and references, in float32.

Each step the controller reads the tip state, sets the actuators, steps, and reads the contact
force from MuJoCo's contact solution (the constraint force of the tip–box pair projected on n).
The scene is a sims.point.scene.Scene.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from sims import controller, friction
from sims.controller import Reference, control
from sims.quiet_mjx import mjx
from sims.trace import Trace, f32, mjx_normal_force


def physics_step(mx, d, u, scene, normal):
    """(next data, contact normal force): one MJX step under controls u, with the object's rolling friction."""
    nu, mu = scene.dim, scene.rolling_friction
    d = d.replace(ctrl=u.astype(jnp.float32))
    if mu > 0:
        fr = friction.force(jnp, d.qvel[:nu], mu, scene.object_mass)
        d = d.replace(qfrc_applied=d.qfrc_applied.at[:nu].set(fr.astype(jnp.float32)))
    d = mjx.step(mx, d)
    return d, mjx_normal_force(d, normal)


def make_rollout(scene, playback="time", batch=None):
    """A jitted function (Reference batch, qpos0 (B, nq), qvel0 (B, nv)) → Trace batch, played as `playback`.

    batch maps the one-rollout function over the batch: `jax.vmap` (None), or a map sharded over devices."""
    with jax.enable_x64(False):
        mx = f32(mjx.put_model(scene.model()))
    nu, r, me, dt = scene.dim, scene.tip_radius, scene.ee_mass, scene.timestep

    def one(ref: Reference, qpos0, qvel0):
        d0 = f32(mjx.make_data(mx)).replace(qpos=qpos0, qvel=qvel0)

        def step(carry, k):
            d, clock = carry
            clock = controller.sense(jnp, playback, ref, clock, k, dt, -ref.normal @ (d.qpos[:nu] - qpos0[:nu]))
            row = controller.row_at(jnp, ref, clock, k * dt, dt, coast=playback == "touch")
            u = control(jnp, row, d.qpos[nu:] + r * ref.normal, d.qvel[nu:], clock.latched, me)
            d, fn = physics_step(mx, d, u, scene, ref.normal)
            c = d.qpos[nu:] + r * ref.normal
            clock = controller.latch(jnp, playback, ref, clock, (k + 1) * dt, c, fn, dt)
            return (d, f32(clock)), (d.qpos[:nu], d.qvel[:nu], c, d.qvel[nu:], fn)

        clock0 = f32(controller.start_clock(jnp, nu))
        _, rows = jax.lax.scan(step, (d0, clock0), jnp.arange(ref.fn.shape[0]))
        return Trace(*rows)

    batched = jax.jit((batch or jax.vmap)(one))

    def rollout(refs: Reference, qpos0, qvel0) -> Trace:
        with jax.enable_x64(False):          # MJX in float32, whatever the planner enabled
            return batched(jax.tree.map(lambda a: jnp.asarray(a, jnp.float32), refs),
                           jnp.asarray(qpos0, jnp.float32), jnp.asarray(qvel0, jnp.float32))

    return rollout
