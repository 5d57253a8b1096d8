"""The rotating object (the paper's full object dynamics): orientation, angular velocity, inertia, contact torque.

Planar (ν = 2): the yaw θ and its rate ω, J ω̇ = ĉ f (the 2-d cross product of the lever
c − y and f).  Spatial (ν = 3): roll-pitch-yaw angles θ (R = R_z R_y R_x), body rates ω,
J ω̇ + ω × J ω = r_b × Rᵀ f (Euler's equations, J diagonal in the body frame), θ̇ = E(θ)⁻¹ ω.
Selected by ``object.model = "rigid"``; `Body` is its static part (a field of Structure).
"""
from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from jaxto.problem import surfaces

MODELS = ("translational", "rigid")


@dataclasses.dataclass(frozen=True)
class Body:
    shape: str = "box"            # surfaces.SHAPES
    n_points: int = 0             # spline points (the shape of object.points)
    free_contact: bool = False    # object.contact_point a range: its s is a decision variable

    def rot_dim(self, dim: int) -> int:
        """Components of θ and of ω: 1 in the plane, 3 in space."""
        return 1 if dim == 2 else 3


def rotation(th):
    """R(θ) of one knot: 2×2 for th of shape (1,), 3×3 (R_z(ψ) R_y(ϑ) R_x(φ), th = (φ, ϑ, ψ)) for (3,)."""
    if th.shape[-1] == 1:
        c, s = jnp.cos(th[0]), jnp.sin(th[0])
        return jnp.array([[c, -s], [s, c]])
    cx, cy, cz = jnp.cos(th)
    sx, sy, sz = jnp.sin(th)
    return jnp.array([[cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
                      [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
                      [-sy, cy * sx, cy * cx]])


def angle_rates(th, om):
    """θ̇ of one knot: ω itself in the plane; E(θ)⁻¹ ω_body for roll-pitch-yaw in space."""
    if th.shape[-1] == 1:
        return om
    (sx, sy), (cx, cy) = jnp.sin(th[:2]), jnp.cos(th[:2])
    p, q, r = om
    w = q * sx + r * cx
    return jnp.stack([p + w * sy / cy, q * cx - r * sx, w / cy])


def cross(a, b):
    """a × b; the scalar (as a 1-vector) in the plane."""
    if a.shape[-1] == 2:
        return (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])[..., None]
    return jnp.cross(a, b)


def spin(om, r):
    """ω × r of a world-frame ω (1-vector in the plane)."""
    if r.shape[-1] == 2:
        return om[..., :1] * jnp.stack([-r[..., 1], r[..., 0]], axis=-1)
    return jnp.cross(om, r)


def angular_acceleration(om, torque_b, inertia):
    """ω̇ = J⁻¹ (τ_b − ω × J ω) (the gyroscopic term vanishes in the plane)."""
    if om.shape[-1] == 1:
        return torque_b / inertia
    return (torque_b - jnp.cross(om, inertia * om)) / inertia


# --- defaults from the shape ---------------------------------------------------------------
def polygon_moments(points, samples=64):
    """(area, centroid, ∫x² dA, ∫y² dA) of the dense polygon of the closed spline."""
    m = len(points)
    u = np.arange(m * samples) / samples
    c = np.asarray(surfaces.spline_eval(jnp.asarray(points, float), jnp.asarray(u))[0])
    x, y = c[:, 0], c[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    area = cr.sum() / 2
    centroid = np.array([((x + x1) * cr).sum(), ((y + y1) * cr).sum()]) / (6 * area)
    ixx = ((x**2 + x * x1 + x1**2) * cr).sum() / 12     # ∫ x² dA
    iyy = ((y**2 + y * y1 + y1**2) * cr).sum() / 12
    return area, centroid, ixx, iyy


def default_inertia(shape, dim, mass, b, points=None):
    """J of a uniform body of the shape about its centre (principal axes along the body axes)."""
    if shape == "box":
        j = [2.0 / 3.0 * mass * b * b] * 3
    elif shape == "sphere":
        j = [(0.5 if dim == 2 else 0.4) * mass * b * b] * 3
    else:
        area, _, ixx, iyy = polygon_moments(points)
        sx, sy, sz = ixx / area, iyy / area, b * b / 3
        j = [mass * (sy + sz), mass * (sx + sz), mass * (sx + sy)]
    return [j[2]] if dim == 2 else j


def parse(d: dict, dim: int):
    """(Body or None, {section: {key: value}}) from a merged scenario dict (validated already)."""
    obj = d.get("object", {})
    if obj.get("model", "translational") != "rigid":
        return None, {}
    shape = obj.get("shape", "box")
    b, mass = float(obj["half_size"]), float(obj["mass"])
    points = [[float(a) for a in p] for p in obj["points"]] if shape == "spline" else None
    cp = obj.get("contact_point")
    if cp is None:
        v = np.asarray(d["initial"]["velocity"], float)
        cp = surfaces.ray_parameter(shape, v)
    free = isinstance(cp, (list, tuple))
    inertia = obj.get("inertia")
    if inertia is None:
        inertia = default_inertia(shape, dim, mass, b, points)
    r = 1 if dim == 2 else 3
    extra = {"object": {"inertia": [float(inertia)] * r if np.ndim(inertia) == 0 else [float(a) for a in inertia],
                        "contact_point": [float(a) for a in cp] if free else [float(cp)] * 2},
             "initial": {k: _vec(d["initial"].get(k, 0.0), r) for k in ("orientation", "angular_velocity")},
             "goal": {"spin": float(d.get("goal", {}).get("spin", np.inf)),
                      "max_rotation": float(d.get("goal", {}).get("max_rotation", np.inf)),
                      "drift": float(d.get("goal", {}).get("drift", 0.0))}}
    if points is not None:
        extra["object"]["points"] = points
    return Body(shape=shape, n_points=len(points or ()), free_contact=free), extra


def _vec(v, r):
    return [float(v)] * r if np.ndim(v) == 0 else [float(a) for a in v]
