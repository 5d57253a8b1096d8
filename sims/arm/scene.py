"""A KUKA LWR 4+ (7 joints) with a rigid tool, beside the object's path: the arm scene, built in code as MJCF.

Kinematics are the LWR's published ones: base to shoulder 0.3105 m, shoulder to elbow 0.4 m,
elbow to wrist 0.39 m, wrist to flange 0.078 m, no link offsets; joint axes z, −y, z, y, z, −y, z
(axes 5–7 meet at the wrist); limits ±170° (A1, A3, A5, A7) and ±120° (A2, A4, A6); speed limits
110, 110, 128, 128, 204, 184, 184 °/s; torque limits 176, 176, 100, 100, 100, 38, 38 N·m. Link masses
are plausible values close to published identifications (about 15 kg in all), each link a cylinder
of radius 6 cm. On the flange a rigid rod (12 cm, 0.3 kg) carries a 1 cm spherical tip (50 g) whose
centre holds the force sensor site (MuJoCo `force` and `accelerometer` sensors there).

The arm stands on the table beside the object's path (its base at MOUNT) so that the tip can ride
along the `halt` workspace (y from 0.2 to 1.0 m at x = z = 0) with the tool pointing along the
contact normal n = −y. Gravity acts on the arm (the controller compensates it with MuJoCo's bias
forces); the object floats on an implicit frictionless table (`gravcomp`), as in the floating scene.
As there, the only contact is the tip–box pair (condim 1, stiff solref); the links do not collide.

The rollout interface is the floating end-effector's (sims/scene.py), so that a study switches
robot with one argument:

    sc = ArmScene(object_mass=M, half_size=b)        # jaxto: simulate.scene(plan, params, robot="arm")
    ref = sc.adapt(controller.playback(...))          # or controller.compliance(...): adds the joint rows (IK)
    q0, v0 = sc.initial_state(y0, yd0, c0, n)         # the arm at the IK solution of c0, at rest
    trace = sims.rollout.make_rollout(sc, playback)(controller.stack(refs), Q0, V0)   # MJX, batched
    trace = sims.c_engine.run_one(sc, ref, q0, v0, playback)                           # C engine, one
    sims.metrics.evaluate(trace, sc.timestep, n, sc.half_size, lo, hi)               # unchanged

`sims.controller.Scene`-like fields (dim, object_mass, half_size, ee_mass, tip_radius, timestep,
solref) mean what they mean there; ee_mass is only the apparent mass that sets the free-motion
damping b_free = 2√(m K_free).
"""
from __future__ import annotations

import dataclasses
import functools

import mujoco
import numpy as np

DEG = np.pi / 180
SHOULDER, UPPER, FOREARM, FLANGE = 0.3105, 0.4, 0.39, 0.078
TOOL_LENGTH, TOOL_MASS, TIP_MASS = 0.12, 0.3, 0.05
# per joint: (offset of its body from the previous one along the previous z, axis, link mass, link length)
JOINTS = ((0.0, (0, 0, 1), 2.7, SHOULDER), (SHOULDER, (0, -1, 0), 2.7, 0.2), (0.2, (0, 0, 1), 2.5, 0.2),
          (0.2, (0, 1, 0), 2.5, 0.2), (0.2, (0, 0, 1), 1.7, 0.19), (0.19, (0, -1, 0), 1.6, 0.0),
          (0.0, (0, 0, 1), 0.3, FLANGE))
LIMITS = np.array([170, 120, 170, 120, 170, 120, 170]) * DEG
SPEED_LIMITS = np.array([110, 110, 128, 128, 204, 184, 184]) * DEG
TORQUE_LIMITS = np.array([176, 176, 100, 100, 100, 38, 38], float)
MOUNT = np.array([-0.45, 0.75, -0.1])      # base on the table surface (the box's bottom face), beside the path
POSTURE = np.array([0.215, -1.187, -0.367, 1.776, 1.716, 1.255, -2.356])   # elbow up, at the start c0 = (0, 0.5, 0)
TOOL_AXIS = np.array([0.0, -1.0, 0.0])     # the tool points along n, towards the object
ARMATURE, DAMPING = 0.05, 0.0              # reflected rotor inertia [kg m²]; no joint friction (uncompensated, it would drag on the object)
NQ_OBJECT = 3


def _cylinder(mass, length, radius=0.06):
    side = mass * (3 * radius**2 + length**2) / 12
    return f"{side:.6g} {side:.6g} {mass * radius**2 / 2:.6g}"


@dataclasses.dataclass(frozen=True)
class ArmScene:
    dim: int = 3
    object_mass: float = 20.0
    half_size: float = 0.1
    ee_mass: float = 3.0
    tip_radius: float = 0.01
    timestep: float = 5e-4
    solref: tuple = (0.002, 1.0)
    rolling_friction: float = 0.0   # μ_r of the object on the table (sims.friction, applied by the rollouts)
    robot: str = "arm"

    def __post_init__(self):
        if self.dim != 3:
            raise ValueError(f"the arm scene needs dimension 3 (got {self.dim})")

    def xml(self) -> str:
        b, r = self.half_size, self.tip_radius
        ob = " ".join([f"{self.object_mass * b * b:.6g}"] * 3)
        links, close = "", ""
        for i, (off, axis, mass, length) in enumerate(JOINTS):
            lim = LIMITS[i] / DEG
            links += (f'<body name="link{i + 1}" pos="0 0 {off}">'
                      f'<joint name="a{i + 1}" axis="{" ".join(map(str, axis))}" range="{-lim:g} {lim:g}" '
                      f'armature="{ARMATURE}" damping="{DAMPING}"/>'
                      f'<inertial pos="0 0 {length / 2:.6g}" mass="{mass}" diaginertia="{_cylinder(mass, length)}"/>'
                      f'<geom type="capsule" fromto="0 0 0 0 0 {max(length, 0.01):.6g}" size="0.06" '
                      f'contype="0" conaffinity="0"/>')
            close += "</body>"
        tool = (f'<body name="tool" pos="0 0 {FLANGE}">'
                f'<inertial pos="0 0 {TOOL_LENGTH / 2}" mass="{TOOL_MASS}" diaginertia="{_cylinder(TOOL_MASS, TOOL_LENGTH, 0.015)}"/>'
                f'<geom type="cylinder" fromto="0 0 0 0 0 {TOOL_LENGTH - r}" size="0.008" contype="0" conaffinity="0"/>'
                f'<body name="tip" pos="0 0 {TOOL_LENGTH}">'
                f'<inertial pos="0 0 0" mass="{TIP_MASS}" diaginertia="{" ".join([f"{0.4 * TIP_MASS * r * r:.6g}"] * 3)}"/>'
                f'<geom name="tip" type="sphere" size="{r}" contype="0" conaffinity="0"/>'
                f'<site name="ft"/></body></body>')
        motors = "".join(f'<motor joint="a{i + 1}" gear="1" ctrllimited="true" ctrlrange="{-t:g} {t:g}"/>'
                         for i, t in enumerate(TORQUE_LIMITS))
        return f"""<mujoco model="jaxto_halt_lwr">
  <option timestep="{self.timestep}" gravity="0 0 -9.81"/>
  <compiler angle="degree"/>
  <worldbody>
    <body name="object" gravcomp="1">
      <joint name="ox" type="slide" axis="1 0 0"/><joint name="oy" type="slide" axis="0 1 0"/><joint name="oz" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{self.object_mass}" diaginertia="{ob}"/>
      <geom name="box" type="box" size="{b} {b} {b}" contype="0" conaffinity="0"/>
    </body>
    <body name="base" pos="{" ".join(map(str, MOUNT))}">{links}{tool}{close}</body>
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
        qvel = np.concatenate([np.asarray(yd0, float), np.zeros(len(JOINTS))])
        return qpos.astype(np.float32), qvel.astype(np.float32)

    def adapt(self, ref):
        """The ArmReference of a Cartesian Reference: joint rows q, q̇, q̈ by IK of its tip points (one per row)."""
        from sims.arm import controller as arm_controller
        return arm_controller.arm_reference(self, ref)


@functools.lru_cache(maxsize=64)
def _ik_point(centre, normal):
    from sims.arm import ik
    q, err = ik.solve_point(np.asarray(centre), np.asarray(normal))
    if err > 1e-4:
        raise ValueError(f"the arm cannot reach the tip point {np.round(centre, 3).tolist()} (IK error {err:.2g} m)")
    return tuple(q.tolist())
