"""The point scene's rollouts advanced in segments, so that a pipeline can sense, plan and swap the reference in between.

`CStepper` (MuJoCo's C engine, one MjData per rollout, float64) and `MjxStepper` (MJX, the batch
vmapped, float32) share sims.engines.stepper's interface: `advance(refs, steps) -> Trace` runs
every rollout of the batch `steps` physics steps from where it stands, with its own Reference
(full length, one row per step from t = 0, played on the "time" clock: row k at step k) and its
own contact latch, and returns those steps' rows. The per-step law is that of
sims.point.mjx_engine and sims.point.c_engine (the impedance controller, rolling friction, the
contact force from the constraint solution).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from sims import controller, engines, friction
from sims.controller import control
from sims.point.mjx_engine import physics_step
from sims.quiet_mjx import mjx
from sims.trace import Trace, c_normal_force, f32, f32_batch


def row(ref, k):
    """Row k of a Reference (the "time" clock)."""
    return ref._replace(c=ref.c[k], cd=ref.cd[k], cdd=ref.cdd[k], fn=ref.fn[k], stiffness=ref.stiffness[k],
                        damping=ref.damping[k])


class CStepper:
    def __init__(self, scene, qpos0, qvel0, segment=None):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states; segment: unused (any step count advances)."""
        self.scene, self.m = scene, engines.model(scene)
        self.data = []
        for q, v in zip(np.atleast_2d(qpos0), np.atleast_2d(qvel0)):
            d = mujoco.MjData(self.m)
            d.qpos[:], d.qvel[:] = q, v
            self.data.append(d)
        self.latched = np.zeros(len(self.data), bool)
        self.k = 0

    def advance(self, refs, steps) -> Trace:
        """refs: a list of B References (or one, shared). Rows (B, steps, ...) of the steps run."""
        refs = refs if isinstance(refs, (list, tuple)) else [refs] * len(self.data)
        sc, nu = self.scene, self.scene.dim
        out = [np.zeros((len(self.data), steps, nu)) for _ in range(4)] + [np.zeros((len(self.data), steps))]
        for b, (d, ref) in enumerate(zip(self.data, refs)):
            n = ref.normal.astype(np.float64)
            ref = ref._replace(normal=n)
            for j in range(steps):
                k = self.k + j
                d.ctrl[:] = control(np, row(ref, k), d.qpos[nu:] + sc.tip_radius * n, d.qvel[nu:], self.latched[b],
                                    sc.ee_mass)
                if sc.rolling_friction > 0:
                    d.qfrc_applied[:nu] = friction.force(np, d.qvel[:nu], sc.rolling_friction, sc.object_mass)
                mujoco.mj_step(self.m, d)
                f = c_normal_force(d, n)
                self.latched[b] |= f > controller.CONTACT_FORCE
                out[0][b, j], out[1][b, j] = d.qpos[:nu], d.qvel[:nu]
                out[2][b, j], out[3][b, j], out[4][b, j] = d.qpos[nu:] + sc.tip_radius * n, d.qvel[nu:], f
        self.k += steps
        return Trace(*out)


class MjxStepper:
    """The same in MJX: one jitted scan of a fixed segment length, called repeatedly (one compilation)."""

    def __init__(self, scene, qpos0, qvel0, segment):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states; segment: physics steps per compiled scan."""
        self.scene, self.segment, self.k = scene, int(segment), 0
        with jax.enable_x64(False):
            mx = f32(mjx.put_model(scene.model()))
            d0 = f32(mjx.make_data(mx))
            q, v = jnp.asarray(np.atleast_2d(qpos0), jnp.float32), jnp.asarray(np.atleast_2d(qvel0), jnp.float32)
            self.state = (jax.vmap(lambda a, b: d0.replace(qpos=a, qvel=b))(q, v), jnp.zeros(q.shape[0], bool))
        nu, r, me = scene.dim, scene.tip_radius, scene.ee_mass

        def one(d, latched, ref, k0):
            def step(carry, k):
                d, latched = carry
                u = control(jnp, row(ref, k), d.qpos[nu:] + r * ref.normal, d.qvel[nu:], latched, me)
                d, fn = physics_step(mx, d, u, scene, ref.normal)
                latched = latched | (fn > controller.CONTACT_FORCE)
                return (d, latched), (d.qpos[:nu], d.qvel[:nu], d.qpos[nu:] + r * ref.normal, d.qvel[nu:], fn)

            (d, latched), rows = jax.lax.scan(step, (d, latched), k0 + jnp.arange(self.segment))
            return d, latched, rows

        self._seg = jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None)))

    @property
    def latched(self):
        """(B,) contact measured so far."""
        return np.asarray(self.state[1])

    def advance(self, refs, steps) -> Trace:
        """refs: a list of B References; steps: a multiple of the segment length."""
        batch = f32_batch(refs, steps, self.segment)
        parts = []
        with jax.enable_x64(False):
            for _ in range(steps // self.segment):
                d, latched, rows = self._seg(*self.state, batch, jnp.int32(self.k))
                self.state = (d, latched)
                self.k += self.segment
                parts.append(rows)
        return Trace(*(np.concatenate([np.asarray(p[i], np.float64) for p in parts], axis=1) for i in range(5)))
