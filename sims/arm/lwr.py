"""The KUKA LWR 4+ (7 joints) with its rigid tool, as the arm scene places it: kinematics, limits, masses, posture.

Kinematics are the LWR's published ones: base to shoulder 0.3105 m, shoulder to elbow 0.4 m,
elbow to wrist 0.39 m, wrist to flange 0.078 m, no link offsets; joint axes z, −y, z, y, z, −y, z
(axes 5–7 meet at the wrist); limits ±170° (A1, A3, A5, A7) and ±120° (A2, A4, A6); speed limits
110, 110, 128, 128, 204, 184, 184 °/s; torque limits 176, 176, 100, 100, 100, 38, 38 N·m. Link masses
are plausible values close to published identifications (about 15 kg in all). On the flange a
rigid rod (12 cm, 0.3 kg) carries a 1 cm spherical tip (50 g). Lengths in m, masses in kg, angles
in rad. The scene's qpos holds the object's NQ_OBJECT slide joints, then the arm's 7 joints.
"""
from __future__ import annotations

import numpy as np

DEG = np.pi / 180
SHOULDER, FLANGE = 0.3105, 0.078          # base to shoulder, wrist to flange (the links between: JOINTS)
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
ARMATURE, DAMPING = 0.05, 0.0              # reflected rotor inertia [kg m²]; no joint friction (uncompensated, it would drag on the object)
NQ_OBJECT = 3                              # the object's slide joints, first in the scene's qpos and qvel
