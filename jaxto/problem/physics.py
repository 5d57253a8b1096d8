"""The physical models of the paper: object, contact geometry, cd-DS force transmission, impact relations."""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from sims import friction

GRAVITY = friction.GRAVITY
FRICTION_EPS = friction.EPS      # m/s, smoothing of the rolling-friction direction
MU_CONTACT = 0.5        # friction pyramid coefficient at the contact


def contact_normal(params):
    """Unit vector opposite the object's initial velocity: the direction the end-effector pushes."""
    return direction_against(params["initial"]["velocity"])


def direction_against(v):
    """−v/|v| for a JAX or a NumPy vector, in the same kind (a Plan is built in NumPy)."""
    return -v / (v @ v) ** 0.5


def tangents(n):
    """Two unit vectors orthogonal to n (for ν = 3; the first one alone for ν = 2)."""
    dim = n.shape[0]
    if dim == 1:
        return jnp.zeros((0, 1))
    if dim == 2:
        return jnp.array([[-n[1], n[0]]])
    ref = jnp.where(jnp.abs(n[2]) < 0.9, jnp.array([0.0, 0.0, 1.0]), jnp.array([1.0, 0.0, 0.0]))
    t1 = jnp.cross(ref, n)
    t1 = t1 / jnp.linalg.norm(t1)
    return jnp.stack([t1, jnp.cross(n, t1)])


def pyramid_signs(k):
    """(2^k, k) NumPy array of every ± combination of k tangent force components: row r gives the
    facet ``signs[r] · f_t ≤ MU_CONTACT n·f`` of the 2^k-sided friction pyramid."""
    return np.array(np.meshgrid(*[[-1.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T


def contact_point(y, params):
    """g(y) = y − b n: the point of the object's face the end-effector touches."""
    return y - params["object"]["half_size"] * contact_normal(params)


def signed_distance(c, y, params):
    """d(c, y) = −n·(c − y) − b, positive when the end-effector is clear of the object."""
    n = contact_normal(params)
    return -(c - y) @ n - params["object"]["half_size"]


def object_acceleration(yd, f, in_contact, params):
    """a = k f / M − μ_r g ẏ / sqrt(|ẏ|² + ε²) (sims.friction per unit mass); broadcasts over leading knot axes."""
    M = params["object"]["mass"]
    return in_contact[..., None] * f / M + friction.force(jnp, yd, params["object"]["rolling_friction"], 1.0)


def cdds_rate(f, fdot, alpha, f_desired):
    """φ = α² (f_d − f) − 2 α ḟ: the critically damped force transmission (cd-DS)."""
    a = alpha[..., None]
    return a**2 * (f_desired - f) - 2.0 * a * fdot


def stiffness(alpha, mass):
    """K = M α² (the impact model matched to the cd-DS)."""
    return mass * alpha**2


def alpha_range(structure, params):
    """(α_lo, α_hi) [1/s] of every contact stage: `force.alpha`, capped by √(K_max / M) where the structure
    has a stiffness limit (K_max = robot.max_stiffness [N/m], M = object.mass [kg], both traced), so that
    K_l = M α_l² ≤ K_max; a cap below α_lo lowers α_lo to it (the robot's limit wins over the range)."""
    lo, hi = params["force"]["alpha"][0], params["force"]["alpha"][1]
    if not structure.stiffness_limit:
        return lo, hi
    cap = jnp.sqrt(params["robot"]["max_stiffness"] / params["object"]["mass"])
    return jnp.minimum(lo, cap), jnp.minimum(hi, cap)


def damping(stiffness_, mass):
    """B = 2 sqrt(M K): critical damping."""
    return 2.0 * jnp.sqrt(mass * stiffness_)
