"""A KUKA LWR 4+ (sims.arm.lwr) with a rigid tool, beside the object's path: the arm scene, built in code as MJCF.

Each link is a cylinder of radius 6 cm; the tool's tip centre holds the force sensor site
(MuJoCo `force` and `accelerometer` sensors there). The arm stands on the table beside the
object's path (its base at lwr.MOUNT) so that the tip can ride along the `halt` workspace (y from
0.2 to 1.0 m at x = z = 0) with the tool pointing along the contact normal n = −y. Gravity acts on
the arm (the controller compensates it with MuJoCo's bias forces); the object floats on an
implicit frictionless table (`gravcomp`), as in the point scene. As there, the only contact is the
tip–box pair (condim 1, stiff solref); the links do not collide.

The scene's interface is the point end-effector's (sims.point.scene), so that a study switches
robot with one name (sims.robots):

    sc = ArmScene(object_mass=M, half_size=b)
    ref = sc.adapt(controller.playback(...))          # or controller.compliance(...): adds the joint rows (IK)
    q0, v0 = sc.initial_state(y0, yd0, c0, n)         # the arm at the IK solution of c0, at rest
    trace = sims.rollout(sc, "c", playback)(controller.stack(refs), Q0, V0)   # or "mjx" (sims.engines)
    sims.metrics.evaluate(trace, sc.timestep, n, sc.half_size, lo, hi)       # unchanged

Its fields are the point scene's (sims.scene_fields); ee_mass is only the apparent mass
that sets the free-motion damping b_free = 2√(m K_free). Its engines: MuJoCo's C engine by default
(sims.arm.c_engine, ArmCStepper; the arm's MJX step compiles and runs slowly on a CPU) and MJX
(sims.arm.mjx_engine, ArmMjxStepper).
"""
from __future__ import annotations

import dataclasses
import functools
from typing import ClassVar

import mujoco
import numpy as np

from sims import engines
from sims.arm import c_engine, ik, lwr, mjx_engine
from sims.arm.controller import CONTROL_PERIOD, arm_reference
from sims.arm.stepping import ArmCStepper, ArmMjxStepper
from sims.engines import Engine
from sims.scene_fields import SceneFields


def _cylinder(mass, length, radius=0.06):
    side = mass * (3 * radius**2 + length**2) / 12
    return f"{side:.6g} {side:.6g} {mass * radius**2 / 2:.6g}"


@dataclasses.dataclass(frozen=True)
class ArmScene(SceneFields):
    """The arm's scene (its fields in SI units); the sims.robots name "arm"."""
    robot: ClassVar[str] = "arm"          # the robot's name in study summaries
    dimensions: ClassVar[tuple] = (3,)     # the values `dim` may take
    engines: ClassVar[dict] = {"c": Engine(c_engine.make_rollout, ArmCStepper, c_engine.run_one),
                               "mjx": Engine(mjx_engine.make_rollout, ArmMjxStepper)}

    ee_mass: float = 3.0            # the apparent mass that sets the free-motion damping (the module docstring)

    def __post_init__(self):
        if self.dim not in self.dimensions:
            raise ValueError(f"the arm scene needs dimension 3 (got {self.dim})")

    def xml(self) -> str:
        b, r = self.half_size, self.tip_radius
        ob = " ".join([f"{self.object_mass * b * b:.6g}"] * 3)
        links, close = "", ""
        for i, (off, axis, mass, length) in enumerate(lwr.JOINTS):
            lim = lwr.LIMITS[i] / lwr.DEG
            links += (f'<body name="link{i + 1}" pos="0 0 {off}">'
                      f'<joint name="a{i + 1}" axis="{" ".join(map(str, axis))}" range="{-lim:g} {lim:g}" '
                      f'armature="{lwr.ARMATURE}" damping="{lwr.DAMPING}"/>'
                      f'<inertial pos="0 0 {length / 2:.6g}" mass="{mass}" diaginertia="{_cylinder(mass, length)}"/>'
                      f'<geom type="capsule" fromto="0 0 0 0 0 {max(length, 0.01):.6g}" size="0.06" '
                      f'contype="0" conaffinity="0"/>')
            close += "</body>"
        tool = (f'<body name="tool" pos="0 0 {lwr.FLANGE}">'
                f'<inertial pos="0 0 {lwr.TOOL_LENGTH / 2}" mass="{lwr.TOOL_MASS}" diaginertia="{_cylinder(lwr.TOOL_MASS, lwr.TOOL_LENGTH, 0.015)}"/>'
                f'<geom type="cylinder" fromto="0 0 0 0 0 {lwr.TOOL_LENGTH - r}" size="0.008" contype="0" conaffinity="0"/>'
                f'<body name="tip" pos="0 0 {lwr.TOOL_LENGTH}">'
                f'<inertial pos="0 0 0" mass="{lwr.TIP_MASS}" diaginertia="{" ".join([f"{0.4 * lwr.TIP_MASS * r * r:.6g}"] * 3)}"/>'
                f'<geom name="tip" type="sphere" size="{r}" contype="0" conaffinity="0"/>'
                f'<site name="ft"/></body></body>')
        motors = "".join(f'<motor joint="a{i + 1}" gear="1" ctrllimited="true" ctrlrange="{-t:g} {t:g}"/>'
                         for i, t in enumerate(lwr.TORQUE_LIMITS))
        return f"""<mujoco model="jaxto_halt_lwr">
  <option timestep="{self.timestep}" gravity="0 0 -9.81"/>
  <compiler angle="degree"/>
  <worldbody>
    <body name="object" gravcomp="1">
      <joint name="ox" type="slide" axis="1 0 0"/><joint name="oy" type="slide" axis="0 1 0"/><joint name="oz" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{self.object_mass}" diaginertia="{ob}"/>
      <geom name="box" type="box" size="{b} {b} {b}" contype="0" conaffinity="0"/>
    </body>
    <body name="base" pos="{" ".join(map(str, lwr.MOUNT))}">{links}{tool}{close}</body>
  </worldbody>
  <contact>
    <pair geom1="tip" geom2="box" condim="1" solref="{self.solref[0]} {self.solref[1]}"/>
  </contact>
  <actuator>{motors}</actuator>
  <sensor><force name="ft_force" site="ft"/><accelerometer name="ft_acc" site="ft"/></sensor>
</mujoco>"""

    def model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.xml())

    def joints_at(self, c, normal) -> np.ndarray:
        """Arm joint angles putting the tip's surface point at c (tool along n), by IK from the posture."""
        return np.asarray(_ik_point(tuple(np.round(np.asarray(c, float) - self.tip_radius * np.asarray(normal), 9)),
                                    tuple(np.asarray(normal, float))))

    def initial_state(self, y0, yd0, c0, normal):
        """(qpos, qvel): the object at y0 moving at yd0, the arm at rest with the tip's surface point at c0."""
        q = self.joints_at(c0, normal)
        qpos = np.concatenate([np.asarray(y0, float), q])
        qvel = np.concatenate([np.asarray(yd0, float), np.zeros(len(lwr.JOINTS))])
        return qpos.astype(np.float32), qvel.astype(np.float32)

    def adapt(self, ref):
        """The ArmReference of a Cartesian Reference: joint rows q, q̇, q̈ by IK of its tip points (one per row)."""
        return arm_reference(self, ref)

    def apparent_mass(self, c, normal, armature=True) -> float:
        """The tip's apparent mass along n [kg], the arm at rest at the IK of the tip point c (tool along n):
        1 / (nᵀ Jₚ M⁻¹ Jₚᵀ n), Jₚ the tip's position Jacobian and M the joint-space mass matrix (the joints'
        armature, their rotors' inertia, included unless armature=False: the links' alone)."""
        m = engines.model(self)
        d = mujoco.MjData(m)
        n = np.asarray(normal, float)
        d.qpos[lwr.NQ_OBJECT:] = self.joints_at(c, n)
        mujoco.mj_forward(m, d)
        jac, mass = np.zeros((3, m.nv)), np.zeros((m.nv, m.nv))
        mujoco.mj_jacSite(m, d, jac, None, m.site("ft").id)
        mujoco.mj_fullM(m, d, mass)
        arm = slice(lwr.NQ_OBJECT, None)
        u, M = jac[:, arm].T @ n, mass[arm, arm]
        if not armature:
            M = M - np.diag(m.dof_armature[arm])
        return float(1.0 / (u @ np.linalg.solve(M, u)))

    def max_stiffness(self, normal, points) -> float:
        """K_max [N/m]: the largest contact-stage stiffness the controller plays without chatter, for this
        scene's object mass M: K_max = m² / (4 M T²), m the smallest apparent mass along n (`apparent_mass`)
        over the tip points `points` (k, 3) the arm reaches, T = CONTROL_PERIOD.

        The stage's damping B = 2√(M K) acts on the tip alone whenever it parts from the object; held over
        T it multiplies the tip's velocity error by 1 − B T / m each tick, which keeps its sign (no
        hammering against the object) while B T ≤ m (docs/arm.md). ValueError when no point is reached."""
        masses = []
        for c in np.atleast_2d(points):
            try:
                masses.append(self.apparent_mass(c, normal))
            except ValueError:              # out of reach: no plan through it plays (adapt refuses it)
                continue
        if not masses:
            raise ValueError("the arm reaches none of the tip points its stiffness limit is taken over")
        return min(masses) ** 2 / (4.0 * self.object_mass * CONTROL_PERIOD**2)


@functools.lru_cache(maxsize=64)
def _ik_point(centre, normal):
    q, err = ik.solve_point(np.asarray(centre), np.asarray(normal))
    if err > 1e-4:
        raise ValueError(f"the arm cannot reach the tip point {np.round(centre, 3).tolist()} (IK error {err:.2g} m)")
    return tuple(q.tolist())
