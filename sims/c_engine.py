"""The same scene and controller in MuJoCo's C engine: one rollout, to cross-check MJX."""
from __future__ import annotations

import mujoco
import numpy as np

from .controller import CONTACT_FORCE, Reference, control
from .rollout import Trace
from .scene import Scene


def contact_normal_force(d, normal):
    """n·f on the object from MuJoCo's contact solution (0 when the pair is apart)."""
    if d.ncon == 0:
        return 0.0
    return float(d.efc_force[d.contact.efc_address[0]] * (d.contact.frame[0, :3] @ normal))


def run_one(scene: Scene, ref: Reference, qpos0, qvel0) -> Trace:
    """One rollout of a Reference (no batch axis) in float64."""
    m = scene.model()
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos0, qvel0
    nu, r = scene.dim, scene.tip_radius
    n = ref.normal.astype(np.float64)
    steps = len(ref.fn)
    y, yd, c, cd = (np.zeros((steps, nu)) for _ in range(4))
    force = np.zeros(steps)
    latched = False
    for k in range(steps):
        row = ref._replace(c=ref.c[k], cd=ref.cd[k], cdd=ref.cdd[k], fn=ref.fn[k],
                           stiffness=ref.stiffness[k], damping=ref.damping[k], normal=n)
        d.ctrl[:] = control(np, row, d.qpos[nu:] + r * n, d.qvel[nu:], latched, scene.ee_mass)
        mujoco.mj_step(m, d)
        force[k] = contact_normal_force(d, n)
        latched = latched or force[k] > CONTACT_FORCE
        y[k], yd[k], c[k], cd[k] = d.qpos[:nu], d.qvel[:nu], d.qpos[nu:] + r * n, d.qvel[nu:]
    return Trace(y, yd, c, cd, force)
