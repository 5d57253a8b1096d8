"""The arm's rollouts in segments (sims.engines.stepper's interface), so that a pipeline can sense, plan and swap references.

`ArmCStepper` (MuJoCo's C engine, one MjData per rollout, float64) and `ArmMjxStepper` (MJX, the
batch vmapped, float32) run the arm's control loop of sims.arm.c_engine and sims.arm.mjx_engine
(Cartesian impedance at 200 Hz, the tool's force sensor read at 100 Hz and latching contact, the
object's rolling friction), carrying each rollout's playback clock from one segment to the next.
`latch` says what latches contact (the stage's gains from the next control tick on): "sensor", the
tool's sensor read at 100 Hz, or "force", the contact force at every physics step (a force signal
as fast as the simulation: the first touch's 1–2 ms spike, which 100 Hz readings miss).
References are ArmReferences (sims.arm.scene.ArmScene.adapt), one row per physics step from t = 0.
Rows are recorded after each step (sims.trace.Trace): c is the tip's surface point from the kinematics of the post-step state, ċ its
velocity (C: MuJoCo's site velocity; MJX: the backward difference of c); `sensed[b]` keeps rollout
b's 100 Hz sensor readings as (time, n·f on the object).
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from sims import controller, engines
from sims.arm import c_engine, mjx_engine
from sims.arm.controller import ticks
from sims.arm.lwr import NQ_OBJECT
from sims.quiet_mjx import mjx
from sims.trace import Trace, c_normal_force, f32, mjx_normal_force, segments

LATCHES = ("sensor", "force")


def _check(playback, latch):
    if playback not in controller.PLAYBACKS:
        raise ValueError(f"playback: one of {controller.PLAYBACKS} (got {playback!r})")
    if latch not in LATCHES:
        raise ValueError(f"latch: one of {LATCHES} (got {latch!r})")


class ArmCStepper:
    def __init__(self, scene, qpos0, qvel0, segment=None, playback="time", latch="sensor"):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states (the arm's joints after the object's 3);
        segment: unused (any step count advances)."""
        _check(playback, latch)
        self.scene, self.m, self.playback, self.latch = scene, engines.model(scene), playback, latch
        self.data, self.y_start = [], []
        for q, v in zip(np.atleast_2d(qpos0), np.atleast_2d(qvel0)):
            d = mujoco.MjData(self.m)
            d.qpos[:], d.qvel[:] = q, v
            self.data.append(d)
            self.y_start.append(np.array(q[:NQ_OBJECT], np.float64))
        self.clocks = [controller.start_clock(np, 3) for _ in self.data]
        self.sensed = [[] for _ in self.data]
        self.recorded = []                # per advance: the joint positions (B, steps, nq) after each step (replays)
        self.work = c_engine.work_buffers(self.m)
        self.k = 0

    @property
    def latched(self):
        """(B,) contact measured so far (by the tool's sensor)."""
        return np.array([bool(c.latched) for c in self.clocks])

    def advance(self, refs, steps) -> Trace:
        """refs: a list of B ArmReferences (or one, shared). Rows (B, steps, ...) of the steps run."""
        refs = refs if isinstance(refs, (list, tuple)) else [refs] * len(self.data)
        sc, m = self.scene, self.m
        site, r, dt = m.site("ft").id, sc.tip_radius, sc.timestep
        per, every = ticks(dt)
        B = len(self.data)
        out = [np.zeros((B, steps, NQ_OBJECT)) for _ in range(4)] + [np.zeros((B, steps))]
        qpos = np.zeros((B, steps, m.nq))
        vel = np.zeros(6)
        for b, (d, ref) in enumerate(zip(self.data, refs)):
            n = np.asarray(ref.normal, np.float64)
            ref = ref._replace(normal=n)
            for j in range(steps):
                k = self.k + j
                if k % per == 0:
                    self.clocks[b], fs = c_engine.tick(m, d, sc, ref, self.clocks[b], k, self.playback, self.y_start[b],
                                                       (k // per) % every == 0, self.work, self.latch == "sensor")
                    if fs is not None:
                        self.sensed[b].append((k * dt, fs))
                c_engine.apply_friction(sc, d)
                mujoco.mj_step(m, d)
                out[4][b, j] = c_normal_force(d, n)
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                mujoco.mj_comVel(m, d)
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
                out[0][b, j], out[1][b, j] = d.qpos[:NQ_OBJECT], d.qvel[:NQ_OBJECT]
                out[2][b, j], out[3][b, j] = d.site_xpos[site] + r * n, vel[3:]
                qpos[b, j] = d.qpos
                if self.latch == "force":
                    self.clocks[b] = controller.latch(np, self.playback, ref, self.clocks[b], (k + 1) * dt, out[2][b, j],
                                                      out[4][b, j], dt)
        self.k += steps
        self.recorded.append(qpos)
        return Trace(*out)

    @property
    def qpos(self) -> np.ndarray:
        """(B, T, nq): every rollout's joint positions (the object's, then the arm's) after each step so far."""
        return np.concatenate(self.recorded, axis=1) if self.recorded else np.zeros((len(self.data), 0, self.m.nq))


@functools.lru_cache(maxsize=8)
def _segment(scene, segment, playback, latch):
    """(the jitted, vmapped scan over a segment's control ticks, the initial MJX data) of a scene, playback and
    latch: built once per process, so that every ArmMjxStepper of them shares its compilations (one per batch
    shape)."""
    per, _ = ticks(scene.timestep)
    m = engines.model(scene)
    site, r, dt, count = m.site("ft").id, scene.tip_radius, scene.timestep, segment // per
    with jax.enable_x64(False):
        mx = f32(mjx.put_model(m))
        d0 = f32(mjx.make_data(mx))

    def one(d, clock, y_start, ref, j0):
        n = ref.normal

        def control_tick(carry, j):
            d, clock = carry
            d, clock, fs, read = mjx_engine.tick(mx, m, scene, playback, ref, d, clock, j, y_start, latch == "sensor")

            def physics(carry, i):
                d, clock = carry
                d = mjx.step(mx, mjx_engine.with_friction(scene, d))
                after = mjx.kinematics(mx, d)
                c, fn = after.site_xpos[site] + r * n, mjx_normal_force(d, n)
                if latch == "force":
                    clock = f32(controller.latch(jnp, playback, ref, clock, ((j * per) + i + 1) * dt, c, fn, dt))
                return (d, clock), (d.qpos[:NQ_OBJECT], d.qvel[:NQ_OBJECT], c, fn)

            (d, clock), rows = jax.lax.scan(physics, (d, clock), jnp.arange(per))
            return (d, clock), (rows, fs, read)

        (d, clock), (rows, fs, read) = jax.lax.scan(control_tick, (d, clock), j0 + jnp.arange(count))
        return d, clock, tuple(a.reshape(-1, *a.shape[2:]) for a in rows), fs, read

    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, 0, None))), d0


class ArmMjxStepper:
    """The same in MJX: one jitted scan over a segment's control ticks (a fixed length), called repeatedly."""

    def __init__(self, scene, qpos0, qvel0, segment, playback="time", latch="sensor"):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states; segment: physics steps per compiled scan
        (a multiple of the control tick)."""
        _check(playback, latch)
        per, _ = ticks(scene.timestep)
        if segment % per:
            raise ValueError(f"segment ({segment} steps) must be a multiple of the control tick ({per} steps)")
        self.scene, self.segment, self.k = scene, int(segment), 0
        self._seg, d0 = _segment(scene, self.segment, playback, latch)
        with jax.enable_x64(False):
            q, v = (jnp.asarray(np.atleast_2d(a), jnp.float32) for a in (qpos0, qvel0))
            clock0 = f32(controller.start_clock(jnp, 3))
            self.state = (jax.vmap(lambda a, b: d0.replace(qpos=a, qvel=b))(q, v),
                          jax.tree.map(lambda a: jnp.broadcast_to(a, (q.shape[0], *a.shape)), clock0), q[:, :NQ_OBJECT])
        self.sensed = [[] for _ in range(q.shape[0])]
        self._last_c = None
        self._per, self._dt = per, scene.timestep

    @property
    def latched(self):
        """(B,) contact measured so far (by the tool's sensor)."""
        return np.asarray(self.state[1].latched)

    def advance(self, refs, steps) -> Trace:
        """refs: a list of B ArmReferences; steps: a multiple of the segment length."""
        def run(batch):
            d, clock, rows, fs, read = self._seg(*self.state, batch, jnp.int32(self.k // self._per))
            self.state = (d, clock, self.state[2])
            j = self.k // self._per + np.arange(self.segment // self._per)
            for b, (f, r) in enumerate(zip(np.asarray(fs, np.float64), np.asarray(read))):
                self.sensed[b].extend(zip(j[r] * self._per * self._dt, f[r]))
            self.k += self.segment
            return rows

        parts = segments(refs, steps, self.segment, run)
        y, yd, c, f = (np.concatenate([p[i] for p in parts], axis=1) for i in range(4))
        before = c[:, :1] if self._last_c is None else self._last_c
        self._last_c = c[:, -1:]
        cd = np.diff(np.concatenate([before, c], axis=1), axis=1) / self._dt
        return Trace(y, yd, c, cd, f)
