"""The arm's rollouts in segments (sims.stepping's interface), so that a pipeline can sense, plan and swap references.

`ArmCStepper` runs the arm's control loop of sims.arm_rollout (Cartesian impedance at 200 Hz, the
tool's force sensor read at 100 Hz and latching contact, the object's rolling friction) in MuJoCo's
C engine, one MjData per rollout, carrying each rollout's playback clock from one segment to the
next. References are ArmReferences (sims.arm.ArmScene.adapt), one row per physics step from t = 0.
Rows are recorded after each step (sims.rollout.Trace): c is the tip's surface point and ċ its
velocity from MuJoCo's kinematics of the post-step state; `sensed[b]` keeps rollout b's 100 Hz
sensor readings as (time, n·f on the object).
"""
from __future__ import annotations

import mujoco
import numpy as np

from . import arm, c_engine, controller
from .arm_rollout import _model, _ticks, apply_friction, c_tick, work_buffers
from .rollout import Trace

NO = arm.NQ_OBJECT


class ArmCStepper:
    def __init__(self, scene, qpos0, qvel0, playback="time"):
        """qpos0 (B, nq), qvel0 (B, nv): the batch's initial states (the arm's joints after the object's 3)."""
        self.scene, self.m, self.playback = scene, _model(scene), playback
        self.data, self.y_start = [], []
        for q, v in zip(np.atleast_2d(qpos0), np.atleast_2d(qvel0)):
            d = mujoco.MjData(self.m)
            d.qpos[:], d.qvel[:] = q, v
            self.data.append(d)
            self.y_start.append(np.array(q[:NO], np.float64))
        self.clocks = [controller.start_clock(np, 3) for _ in self.data]
        self.sensed = [[] for _ in self.data]
        self.work = work_buffers(self.m)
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
        per, every = _ticks(sc)
        B = len(self.data)
        out = [np.zeros((B, steps, NO)) for _ in range(4)] + [np.zeros((B, steps))]
        vel = np.zeros(6)
        for b, (d, ref) in enumerate(zip(self.data, refs)):
            n = np.asarray(ref.normal, np.float64)
            ref = ref._replace(normal=n)
            for j in range(steps):
                k = self.k + j
                if k % per == 0:
                    self.clocks[b], fs = c_tick(m, d, sc, ref, self.clocks[b], k, self.playback, self.y_start[b],
                                                (k // per) % every == 0, self.work)
                    if fs is not None:
                        self.sensed[b].append((k * dt, fs))
                apply_friction(sc, d)
                mujoco.mj_step(m, d)
                out[4][b, j] = c_engine.contact_normal_force(d, n)
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                mujoco.mj_comVel(m, d)
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
                out[0][b, j], out[1][b, j] = d.qpos[:NO], d.qvel[:NO]
                out[2][b, j], out[3][b, j] = d.site_xpos[site] + r * n, vel[3:]
        self.k += steps
        return Trace(*out)
