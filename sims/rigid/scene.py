"""A scene with a rotating object (the rigid model's plans): planar yaw, the object's own shape, and its replay.

The object slides on x, y and turns about z (slide, slide, hinge: the plan's planar motion),
as a box, a sphere or, for a closed spline, a mesh of the sampled curve extruded to
±half_size (MuJoCo collides with a mesh's convex hull: the spline's outline where it is
convex).  The end-effector is a spherical tip on x, y slides; their one contact pair has
friction (condim="3", μ = the plan's μ_c), since an off-centre plan steers the torque with
a tangential share of the force.  The replay follows the plan's contact point: per step the tip's
actuator force is m_e c̈ + f (the planned contact force: the object pushes back with it) and a
stiff PD on the tip's surface point c = centre + r n(t), n the planned, rotating push
direction.  Everything here takes plain arrays; `run_c` replays in MuJoCo's C engine and `run_mjx`
the same model in MJX (`replay` picks one by its sims.engines name).
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import mujoco
import numpy as np

from sims.controller import hermite


@dataclasses.dataclass(frozen=True)
class RigidScene:
    """The rotating object's scene (its fields in SI units); the end-effector is the point robot's tip on x, y."""
    robot: ClassVar[str] = "point"      # the robot's name in study summaries (sims.robots)
    shape: str = "box"                  # "box" | "sphere" | "spline"
    object_mass: float = 20.0
    inertia: float = 0.1333             # J about z
    half_size: float = 0.1
    outline: tuple = ()                 # the spline's sampled section ((x, y), ...), counter-clockwise
    ee_mass: float = 2.0
    tip_radius: float = 0.01
    timestep: float = 5e-4
    solref: tuple = (0.002, 1.0)
    friction: float = 0.5               # μ at the tip (the planner's MU_CONTACT)

    def geom(self) -> tuple[str, str]:
        """(asset, geom) XML of the object's collision shape."""
        b = self.half_size
        if self.shape == "box":
            return "", f'<geom name="obj" type="box" size="{b} {b} {b}" contype="0" conaffinity="0"/>'
        if self.shape == "sphere":
            return "", f'<geom name="obj" type="sphere" size="{b}" contype="0" conaffinity="0"/>'
        v = " ".join(f"{x:.6g} {y:.6g} {z:g}" for x, y in self.outline for z in (-b, b))
        return (f'<asset><mesh name="outline" vertex="{v}"/></asset>',
                '<geom name="obj" type="mesh" mesh="outline" contype="0" conaffinity="0"/>')

    def xml(self) -> str:
        asset, geom = self.geom()
        m, j, me, r = self.object_mass, self.inertia, self.ee_mass, self.tip_radius
        return f"""<mujoco model="jaxto_rigid">
  <option timestep="{self.timestep}" gravity="0 0 0"/>
  <compiler inertiafromgeom="false"/>
  {asset}
  <worldbody>
    <body name="object">
      <joint name="ox" type="slide" axis="1 0 0"/><joint name="oy" type="slide" axis="0 1 0"/>
      <joint name="oz" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{m}" diaginertia="{j} {j} {j}"/>
      {geom}
    </body>
    <body name="ee">
      <joint name="ex" type="slide" axis="1 0 0"/><joint name="ey" type="slide" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="{me}" diaginertia="{me * r * r:.6g} {me * r * r:.6g} {me * r * r:.6g}"/>
      <geom name="tip" type="sphere" size="{r}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact><pair geom1="tip" geom2="obj" condim="3" friction="{self.friction} {self.friction} 0 0 0"
    solref="{self.solref[0]} {self.solref[1]}"/></contact>
  <actuator><motor joint="ex" gear="1"/><motor joint="ey" gear="1"/></actuator>
</mujoco>"""

    def model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.xml())


def reference(time, c, cd, f, normal, timestep, steps):
    """Per physics step: the tip's (c, ċ, c̈) from one Hermite curve through the knots, f and n linear; held after the plan."""
    t = np.arange(steps) * timestep
    c_r, cd_r, cdd_r = hermite(t, time, c, cd)
    after = t > time[-1]
    cd_r[after], cdd_r[after] = 0.0, 0.0
    f_r = np.stack([np.interp(t, time, f[:, i], right=0.0) for i in range(2)], 1)
    n_r = np.stack([np.interp(t, time, normal[:, i]) for i in range(2)], 1)
    return c_r, cd_r, cdd_r, f_r, n_r / np.linalg.norm(n_r, axis=1, keepdims=True)


def actuation(ref_k, q_ee, qd_ee, ee_mass, r, k=5000.0):
    """The tip's actuator force at one step: feed-forward m_e c̈ + f and a critically damped PD on its surface point."""
    c_r, cd_r, cdd_r, f_r, n_r = ref_k
    return ee_mass * cdd_r + f_r + k * (c_r - (q_ee + r * n_r)) + 2 * np.sqrt(k * ee_mass) * (cd_r - qd_ee)


def initial_state(y0, yd0, th0, om0, c0, n0, r):
    """(qpos, qvel): object at (y0, θ0) moving at (ẏ0, ω0), the tip's surface point at c0 at rest."""
    qpos = np.concatenate([y0, [th0], np.asarray(c0) - r * np.asarray(n0)])
    return qpos, np.concatenate([yd0, [om0], [0.0, 0.0]])


def run_c(scene: RigidScene, ref, qpos0, qvel0, record=None):
    """One rollout in MuJoCo's C engine: per step the object's (x, y, θ), its velocities and the tip–object gap.

    record: a dict that receives, per step, "qpos" and "qvel" (T, 5) (the object's x, y, θ, then the tip's
    x, y) and "force" (T,), the contact's normal force on the object [N] (MuJoCo's contact solution)."""
    m = scene.model()
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:] = qpos0, qvel0
    steps = len(ref[0])
    qpos, qvel, force = np.zeros((steps, 5)), np.zeros((steps, 5)), np.zeros(steps)
    wrench = np.zeros(6)
    for k in range(steps):
        d.ctrl[:] = actuation([a[k] for a in ref], d.qpos[3:], d.qvel[3:], scene.ee_mass, scene.tip_radius)
        mujoco.mj_step(m, d)
        qpos[k], qvel[k] = d.qpos, d.qvel
        for i in range(d.ncon):              # the pair's contacts (a mesh may give several): the normal components
            mujoco.mj_contactForce(m, d, i, wrench)
            force[k] += wrench[0]
    if record is not None:
        record.update(qpos=qpos, qvel=qvel, force=force)
    return qpos[:, :3], qvel[:, :3], gaps(scene, qpos)


def gaps(scene: RigidScene, qpos):
    """The tip–object distance (negative: penetration) at each row of qpos, by MuJoCo's geom distance."""
    m = scene.model()
    d = mujoco.MjData(m)
    g1, g2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "tip"), mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obj")
    out = np.zeros(len(qpos))
    for k, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[k] = mujoco.mj_geomDistance(m, d, g1, g2, 0.05, None)
    return out


def run_mjx(scene: RigidScene, ref, qpos0, qvel0):
    """The same rollout in MJX (one jitted scan, in MJX's dtype: float64 under jax_enable_x64); gaps as `run_c`'s."""
    import jax
    import jax.numpy as jnp

    from sims.quiet_mjx import mjx

    m = mjx.put_model(scene.model())
    d0 = mjx.make_data(m)
    dtype = d0.qpos.dtype
    d0 = d0.replace(qpos=jnp.asarray(qpos0, dtype), qvel=jnp.asarray(qvel0, dtype))
    me, r = scene.ee_mass, scene.tip_radius

    def step(d, ref_k):
        d = d.replace(ctrl=actuation(ref_k, d.qpos[3:], d.qvel[3:], me, r, k=5000.0).astype(dtype))
        d = mjx.step(m, d)
        return d, (d.qpos, d.qvel)

    xs = tuple(jnp.asarray(a, dtype) for a in ref)
    _, (qpos, qvel) = jax.jit(lambda d, x: jax.lax.scan(step, d, x))(d0, xs)
    qpos, qvel = np.asarray(qpos, float), np.asarray(qvel, float)
    return qpos[:, :3], qvel[:, :3], gaps(scene, qpos)


REPLAYS = {"mjx": run_mjx, "c": run_c}      # engine name (sims.engines.ENGINES) → replay


def replay(scene: RigidScene, engine, ref, qpos0, qvel0):
    """The replay of `ref` (`reference`'s arrays) from (qpos0, qvel0) (`initial_state`) in `engine` (REPLAYS):
    per step the object's (x, y, θ) (T, 3), its velocities (T, 3) and the tip–object gap (T,) [m]."""
    if engine not in REPLAYS:
        raise ValueError(f"engine {engine!r}: one of {tuple(REPLAYS)}")
    return REPLAYS[engine](scene, ref, qpos0, qvel0)
