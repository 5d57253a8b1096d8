"""The point scene's rollouts advanced in segments, so that a pipeline can sense, plan and swap the reference in between.

`CStepper` (MuJoCo's C engine, one MjData per rollout, float64) and `MjxStepper` (MJX, the batch
vmapped, float32) share sims.engines.stepper's interface: `advance(refs, steps) -> Trace` runs
every rollout of the batch `steps` physics steps from where it stands, with its own Reference
(full length, one row per step from t = 0, played as `playback`: sims.controller.PLAYBACKS but
"progress") and its own contact latch (the contact force, every physics step), and returns those
steps' rows. The per-step law is that of
sims.point.mjx_engine and sims.point.c_engine (the impedance controller, rolling friction, the
contact force from the constraint solution).
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from sims import controller, engines, friction
from sims.controller import control
from sims.point.mjx_engine import physics_step
from sims.quiet_mjx import mjx
from sims.trace import Trace, c_normal_force, f32, segments

STEPPER_PLAYBACKS = ("time", "trigger", "touch")   # "progress" needs the object's start, which a segment has not


def check_playback(playback, latch):
    """ValueError naming what is wrong for a point stepper's playback and latch (the point has no force sensor)."""
    if playback not in STEPPER_PLAYBACKS:
        raise ValueError(f"playback: one of {STEPPER_PLAYBACKS} for a stepper (got {playback!r})")
    if latch != "force":
        raise ValueError(f"latch: the point robot latches on the contact force (\"force\"; got {latch!r})")


class CStepper:
    def __init__(self, scene, qpos0, qvel0, segment=None, playback="time", latch="force"):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states; segment: unused (any step count advances)."""
        check_playback(playback, latch)
        self.scene, self.m, self.playback = scene, engines.model(scene), playback
        self.data = []
        for q, v in zip(np.atleast_2d(qpos0), np.atleast_2d(qvel0)):
            d = mujoco.MjData(self.m)
            d.qpos[:], d.qvel[:] = q, v
            self.data.append(d)
        self.clocks = [controller.start_clock(np, scene.dim) for _ in self.data]
        self.k = 0

    @property
    def latched(self):
        """(B,) contact measured so far."""
        return np.array([bool(c.latched) for c in self.clocks])

    def advance(self, refs, steps) -> Trace:
        """refs: a list of B References (or one, shared). Rows (B, steps, ...) of the steps run."""
        refs = refs if isinstance(refs, (list, tuple)) else [refs] * len(self.data)
        sc, nu, dt, coast = self.scene, self.scene.dim, self.scene.timestep, self.playback == "touch"
        out = [np.zeros((len(self.data), steps, nu)) for _ in range(4)] + [np.zeros((len(self.data), steps))]
        for b, (d, ref) in enumerate(zip(self.data, refs)):
            n = ref.normal.astype(np.float64)
            ref = ref._replace(normal=n)
            clock = self.clocks[b]
            for j in range(steps):
                k = self.k + j
                row = controller.row_at(np, ref, clock, k * dt, dt, coast=coast)
                d.ctrl[:] = control(np, row, d.qpos[nu:] + sc.tip_radius * n, d.qvel[nu:], clock.latched, sc.ee_mass)
                if sc.rolling_friction > 0:
                    d.qfrc_applied[:nu] = friction.force(np, d.qvel[:nu], sc.rolling_friction, sc.object_mass)
                mujoco.mj_step(self.m, d)
                f = c_normal_force(d, n)
                clock = controller.latch(np, self.playback, ref, clock, (k + 1) * dt, d.qpos[nu:] + sc.tip_radius * n, f,
                                         dt)
                out[0][b, j], out[1][b, j] = d.qpos[:nu], d.qvel[:nu]
                out[2][b, j], out[3][b, j], out[4][b, j] = d.qpos[nu:] + sc.tip_radius * n, d.qvel[nu:], f
            self.clocks[b] = clock
        self.k += steps
        return Trace(*out)


@functools.lru_cache(maxsize=8)
def _segment(scene, segment, playback):
    """(the jitted, vmapped scan of `segment` physics steps, the initial MJX data) of a scene and playback: built
    once per process, so that every MjxStepper of them shares its compilations (one per batch shape)."""
    nu, r, me, dt = scene.dim, scene.tip_radius, scene.ee_mass, scene.timestep
    with jax.enable_x64(False):
        mx = f32(mjx.put_model(engines.model(scene)))
        d0 = f32(mjx.make_data(mx))

    def one(d, clock, ref, k0):
        def step(carry, k):
            d, clock = carry
            row = controller.row_at(jnp, ref, clock, k * dt, dt, coast=playback == "touch")
            u = control(jnp, row, d.qpos[nu:] + r * ref.normal, d.qvel[nu:], clock.latched, me)
            d, fn = physics_step(mx, d, u, scene, ref.normal)
            c = d.qpos[nu:] + r * ref.normal
            clock = f32(controller.latch(jnp, playback, ref, clock, (k + 1) * dt, c, fn, dt))
            return (d, clock), (d.qpos[:nu], d.qvel[:nu], c, d.qvel[nu:], fn)

        (d, clock), rows = jax.lax.scan(step, (d, clock), k0 + jnp.arange(segment))
        return d, clock, rows

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None))), d0


class MjxStepper:
    """The same in MJX: one jitted scan of a fixed segment length, called repeatedly (one compilation)."""

    def __init__(self, scene, qpos0, qvel0, segment, playback="time", latch="force"):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states; segment: physics steps per compiled scan."""
        check_playback(playback, latch)
        self.scene, self.segment, self.k = scene, int(segment), 0
        self._seg, d0 = _segment(scene, self.segment, playback)
        with jax.enable_x64(False):
            q, v = jnp.asarray(np.atleast_2d(qpos0), jnp.float32), jnp.asarray(np.atleast_2d(qvel0), jnp.float32)
            clock0 = f32(controller.start_clock(jnp, scene.dim))
            self.state = (jax.vmap(lambda a, b: d0.replace(qpos=a, qvel=b))(q, v),
                          jax.tree.map(lambda a: jnp.broadcast_to(a, (q.shape[0], *a.shape)), clock0))

    @property
    def latched(self):
        """(B,) contact measured so far."""
        return np.asarray(self.state[1].latched)

    def advance(self, refs, steps) -> Trace:
        """refs: a list of B References; steps: a multiple of the segment length."""
        def run(batch):
            d, clock, rows = self._seg(*self.state, batch, jnp.int32(self.k))
            self.state = (d, clock)
            self.k += self.segment
            return rows

        parts = segments(refs, steps, self.segment, run)
        return Trace(*(np.concatenate([p[i] for p in parts], axis=1) for i in range(5)))
