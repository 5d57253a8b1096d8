"""The scene, built in code: an object box and an end-effector tip on slide joints, one rigid frictionless contact.

No gravity: the object slides on an implicit frictionless table. The end-effector is a body of
apparent mass m_e with a spherical tip, driven by one force actuator per axis. The only
contact is an explicit tip–box pair with condim="1" (frictionless; in MJX condim 3 with zero
friction gives no force at all) and a stiff solref, so an unplanned impact is violent.

Coordinates follow the plan: c is the tip's surface point facing the object, so the tip's
centre sits at c − r n (n: the contact normal, from the end-effector towards the object), and
the signed distance is d = −n·(c − y) − b.

The scene plays in both engines (sims.engines): MJX by default (sims.point.mjx_engine, with
MjxStepper) and MuJoCo's C engine (sims.point.c_engine, with CStepper).
"""
from __future__ import annotations

import dataclasses
from typing import ClassVar

import mujoco
import numpy as np

from sims.engines import Engine
from sims.point import c_engine, mjx_engine
from sims.point.stepping import CStepper, MjxStepper
from sims.scene_fields import SceneFields

AXES = ("x", "y", "z")


@dataclasses.dataclass(frozen=True)
class Scene(SceneFields):
    """The point end-effector's scene (its fields in SI units); the sims.robots name "point" (alias "floating")."""
    robot: ClassVar[str] = "point"         # the robot's name in study summaries (sims.robots)
    dimensions: ClassVar[tuple] = (1, 2, 3)  # the values `dim` may take
    engines: ClassVar[dict] = {"mjx": Engine(mjx_engine.make_rollout, MjxStepper),
                               "c": Engine(c_engine.make_rollout, CStepper, c_engine.run_one)}

    def xml(self) -> str:
        def joints(prefix):
            return "".join(f'<joint name="{prefix}{a}" type="slide" axis="{" ".join("1" if i == j else "0" for j in range(3))}"/>'
                           for i, a in enumerate(AXES[:self.dim]))

        b, r = self.half_size, self.tip_radius
        inertia = lambda m, s: " ".join([f"{m * s * s:.6g}"] * 3)  # noqa: E731 (no rotation: any positive value)
        motors = "".join(f'<motor joint="e{a}" gear="1"/>' for a in AXES[:self.dim])
        return f"""<mujoco model="jaxto_halt">
  <option timestep="{self.timestep}" gravity="0 0 0"/>
  <worldbody>
    <body name="object">{joints("o")}
      <inertial pos="0 0 0" mass="{self.object_mass}" diaginertia="{inertia(self.object_mass, b)}"/>
      <geom name="box" type="box" size="{b} {b} {b}" contype="0" conaffinity="0"/>
    </body>
    <body name="ee">{joints("e")}
      <inertial pos="0 0 0" mass="{self.ee_mass}" diaginertia="{inertia(self.ee_mass, r)}"/>
      <geom name="tip" type="sphere" size="{r}" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <contact>
    <pair geom1="tip" geom2="box" condim="1" solref="{self.solref[0]} {self.solref[1]}"/>
  </contact>
  <actuator>{motors}</actuator>
</mujoco>"""

    def model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.xml())

    def adapt(self, ref):
        """The reference this scene's rollouts take: a Reference as it is (the arm scene adds joint rows)."""
        return ref

    def max_stiffness(self, normal, points):
        """None: no stiffness limit of its own (the arm scene's rule, m_e² / (4 M T²) with its law applied
        at every physics step T, allows 200 kN/m for 20 kg, far above any α of `force.alpha`)."""
        return None

    def initial_state(self, y0, yd0, c0, normal):
        """(qpos, qvel) with the object at y0 moving at yd0 and the tip's surface point at c0, at rest."""
        n = np.asarray(normal, np.float64)
        qpos = np.concatenate([y0, np.asarray(c0) - self.tip_radius * n])
        qvel = np.concatenate([yd0, np.zeros(self.dim)])
        return qpos.astype(np.float32), qvel.astype(np.float32)

