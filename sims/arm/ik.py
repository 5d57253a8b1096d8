"""Inverse kinematics of the arm in JAX: damped least squares with joint limits and a null-space posture term.

The task is the tip centre p(q) and the tool axis z(q) (the last link's z) along the contact normal
n; the roll about the tool's own axis is free (the tool and its spherical tip are round), so the
task has 5 rows, h(q) = (p, e₁·z, e₂·z) with e₁, e₂ ⟂ n, and the arm keeps 2 redundant degrees of
freedom. One step: Δq = J⁺ (h* − h) + (I − J⁺J) k (q_posture − q), J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹ (the projector
undamped, so that the posture term cannot bias the task), then q is
clipped to the joint limits less a margin. Forward kinematics is written here from sims.arm.lwr's
kinematic table (a product of rotations about the joint axes and offsets along the links), so that
MuJoCo's own kinematics is an independent check of it. Everything runs in float64.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from sims.arm import lwr

MARGIN = 2 * lwr.DEG          # keep this far inside every joint limit
MAX_STEP = 0.2                # rad: a step's largest joint change (far seeds)


def _rot(axis, angle):
    """Rotation matrix about a unit axis (Rodrigues)."""
    k = jnp.asarray(axis, jnp.float64)
    K = jnp.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return jnp.eye(3) + jnp.sin(angle) * K + (1 - jnp.cos(angle)) * K @ K


def fk(q):
    """(tip centre, tool axis) of joint angles q (7,), in the world frame."""
    R, p = jnp.eye(3), jnp.asarray(lwr.MOUNT, jnp.float64)
    for (off, axis, _, _), qi in zip(lwr.JOINTS, q):
        p = p + R[:, 2] * off
        R = R @ _rot(axis, qi)
    return p + R[:, 2] * (lwr.FLANGE + lwr.TOOL_LENGTH), R[:, 2]


def perp(xp, n):
    """Two unit vectors perpendicular to n (and to each other), as rows; xp: numpy or jax.numpy."""
    n = n / xp.linalg.norm(n)
    e1 = xp.cross(n, xp.eye(3, dtype=n.dtype)[xp.argmin(xp.abs(n))])
    e1 = e1 / xp.linalg.norm(e1)
    return xp.stack([e1, xp.cross(n, e1)])


def _perp(n):
    return perp(np, np.asarray(n, np.float64))


def task(q, perp):
    p, z = fk(q)
    return jnp.concatenate([p, perp @ z])


def task_jacobian(q, perp):
    return jax.jacfwd(task)(q, perp)


def dls_step(q, target, perp, posture, lam, k_null):
    J = task_jacobian(q, perp)
    r = target - task(q, perp)
    JJ, eye = J @ J.T, jnp.eye(J.shape[0])
    null = jnp.eye(q.shape[0]) - J.T @ jnp.linalg.solve(JJ + 1e-12 * eye, J)   # exact: no leak into the task
    dq = J.T @ jnp.linalg.solve(JJ + lam**2 * eye, r) + null @ (k_null * (posture - q))
    dq = dq * jnp.minimum(1.0, MAX_STEP / (jnp.max(jnp.abs(dq)) + 1e-12))
    lim = jnp.asarray(lwr.LIMITS) - MARGIN
    return jnp.clip(q + dq, -lim, lim)


def _target(centre, perp):
    return jnp.concatenate([jnp.asarray(centre), jnp.zeros(2)])


@functools.partial(jax.jit, static_argnames="iterations")
def _solve(centres, perp, seed, posture, iterations):
    def one(c):
        def body(q, _):
            return dls_step(q, _target(c, perp), perp, posture, 0.02, 0.1), None
        q, _ = jax.lax.scan(body, seed, None, length=iterations)
        return q
    return jax.vmap(one)(centres)


def solve_points(centres, normal, iterations=300, seed=None, posture=None):
    """Joint angles (B, 7) for tip centres (B, 3) with the tool along `normal`, and each one's task error [m or rad]."""
    with jax.enable_x64(True):
        perp = jnp.asarray(_perp(normal))
        seed = jnp.asarray(lwr.POSTURE if seed is None else seed, jnp.float64)
        posture = seed if posture is None else jnp.asarray(posture, jnp.float64)
        c = jnp.asarray(np.atleast_2d(centres), jnp.float64)
        q = _solve(c, perp, seed, posture, iterations)
        err = jax.vmap(lambda qi, ci: jnp.linalg.norm(_target(ci, perp) - task(qi, perp)))(q, c)
        return np.asarray(q), np.asarray(err)


def solve_point(centre, normal):
    """(q, task error) for one tip centre, from the arm's posture seed."""
    q, err = solve_points(np.asarray(centre)[None], normal)
    return q[0], float(err[0])


@functools.partial(jax.jit, static_argnames="iterations")
def _track(centres, perp, q0, iterations):
    def row(q, c):
        q = jax.lax.fori_loop(0, iterations, lambda _, q: dls_step(q, _target(c, perp), perp, q0, 1e-3, 0.05), q)
        return q, (q, jnp.linalg.norm(_target(c, perp)[:3] - task(q, perp)[:3]),
                   jnp.linalg.norm(task(q, perp)[3:]))
    _, out = jax.lax.scan(row, q0, centres)
    return out


def track(centres, normal, q0, iterations=3):
    """IK along a trajectory of tip centres (T, 3), warm-started row by row from q0, the posture kept at q0.

    Returns (q (T, 7), position error (T,) [m], tool-axis error (T,) [rad]), errors by forward kinematics.
    """
    with jax.enable_x64(True):
        q, ep, ea = _track(jnp.asarray(centres, jnp.float64), jnp.asarray(_perp(normal)),
                           jnp.asarray(q0, jnp.float64), iterations)
        return np.asarray(q), np.asarray(ep), np.asarray(ea)


def joint_velocity(q, tip_velocity, normal):
    """Least-norm joint velocities giving the tip `tip_velocity` (..., 3) with the tool axis still, at q (..., 7)."""
    with jax.enable_x64(True):
        perp = jnp.asarray(_perp(normal))

        def one(qi, v):
            J = task_jacobian(qi, perp)
            return jnp.linalg.pinv(J) @ jnp.concatenate([v, jnp.zeros(2)])
        f = jax.vmap(one)
        return np.asarray(f(jnp.asarray(q, jnp.float64).reshape(-1, 7),
                            jnp.asarray(tip_velocity, jnp.float64).reshape(-1, 3))).reshape(np.shape(q))
