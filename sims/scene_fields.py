"""The fields every translating-object scene shares (the point end-effector's and the arm's), in SI units."""
from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class SceneFields:
    """dim: the motion's dimension; the object (a box of mass object_mass and half side half_size) and the
    end-effector (apparent mass ee_mass, a spherical tip of radius tip_radius); the physics timestep [s], the
    tip–object contact's MuJoCo solref (sims.contact) and the object's rolling friction μ_r on the table
    (sims.friction, applied by the rollouts)."""
    dim: int = 3
    object_mass: float = 20.0
    half_size: float = 0.1
    ee_mass: float = 2.0
    tip_radius: float = 0.01
    timestep: float = 5e-4
    solref: tuple = (0.002, 1.0)
    rolling_friction: float = 0.0
