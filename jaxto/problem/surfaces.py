"""Object surfaces in the body frame: box, sphere and closed cubic spline, as smooth JAX functions.

Each shape gives the signed distance d(p) of a body-frame point p (positive outside) and its
closed boundary curve in the horizontal section (z = 0) parameterised by s ∈ [0, 1): the
contact point g_pt(s) and the outward normal there.  The spline is the paper's
representation: the periodic C² cubic through the points (counter-clockwise, knot j at
s = j/m), its distance found by a dense sampling and Newton steps on the curve parameter.
In ν = 3 the spline is extruded into a vertical prism (of half-height `half_size` in the
scene); its distance is that of the curve (the caps are left out: the workspace keeps the
end-effector beside the object).

The box's d is b (Σ (p_i/b)^k)^(1/k) − b with k = 40, a superellipsoid: exactly the face's
distance in front of the middle of a face (to rounding), within 2 % of b of the box near its
corners.  A hard max (or a sharp log-sum-exp) would do as well for the constraint, but its
derivative is exactly zero in all but one coordinate at almost every point, and the derivative
pattern of `solvers` is found at random points: it would miss entries that matter later.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

SHAPES = ("box", "sphere", "spline")
BOX_POWER = 40
SAMPLES = 24             # per spline segment, to start the nearest-point Newton steps
NEWTON = 12


# --- the closed cubic spline --------------------------------------------------------------
def _second_derivative_map(m: int) -> np.ndarray:
    """The linear map P ↦ M (second derivatives of the periodic cubic), for uniform knots."""
    A = 4.0 * np.eye(m) + np.roll(np.eye(m), 1, 1) + np.roll(np.eye(m), -1, 1)
    D = -2.0 * np.eye(m) + np.roll(np.eye(m), 1, 1) + np.roll(np.eye(m), -1, 1)
    return 6.0 * np.linalg.solve(A, D)


def spline_eval(points, u):
    """C(u), C'(u), C''(u) of the closed spline at curve parameter u ∈ R (period m = len(points))."""
    m = points.shape[0]
    M = jnp.asarray(_second_derivative_map(m)) @ points
    u = jnp.mod(u, m)
    j = jnp.clip(jnp.floor(u), 0, m - 1)
    t = (u - j)[..., None]
    j = j.astype(int)
    j1 = jnp.mod(j + 1, m)
    p0, p1, m0, m1 = points[j], points[j1], M[j], M[j1]
    c = (1 - t) * p0 + t * p1 + ((1 - t) ** 3 - (1 - t)) * m0 / 6 + (t**3 - t) * m1 / 6
    dc = p1 - p0 + (1 - 3 * (1 - t) ** 2) * m0 / 6 + (3 * t**2 - 1) * m1 / 6
    ddc = (1 - t) * m0 + t * m1
    return c, dc, ddc


def _outward(tangent):
    """Outward unit normal of a counter-clockwise curve: the tangent turned clockwise."""
    n = jnp.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
    return n / jnp.linalg.norm(n, axis=-1, keepdims=True)


def spline_nearest(points, p):
    """Curve parameter u* of the nearest point to the planar point p."""
    m = points.shape[0]
    grid = jnp.arange(m * SAMPLES) / SAMPLES
    c, _, _ = spline_eval(points, grid)
    u = grid[jnp.argmin(jnp.sum((c - p) ** 2, axis=-1))]
    for _ in range(NEWTON):
        c, dc, ddc = spline_eval(points, u)
        g = (c - p) @ dc
        h = jnp.maximum(dc @ dc + (c - p) @ ddc, 0.1 * dc @ dc)
        u = u - jnp.clip(g / h, -0.5, 0.5)
    return u


def spline_distance(points, p):
    """Signed distance of the planar point p to the closed spline (positive outside).

    The nearest parameter is found without derivatives; one more Newton step, differentiated,
    carries its implicit derivative in p and the points (so the Hessian has the curvature term)."""
    u = jax.lax.stop_gradient(spline_nearest(points, p))
    c, dc, ddc = spline_eval(points, u)
    u = u - (c - p) @ dc / (dc @ dc + (c - p) @ ddc)
    c, dc, _ = spline_eval(points, u)
    return (p - c) @ _outward(dc)


# --- dispatch by shape ----------------------------------------------------------------------
def signed_distance(shape: str, p, obj):
    """d(p) of the body-frame point p for the object's parameters `obj` (half_size, points)."""
    b = obj["half_size"]
    if shape == "sphere":
        return jnp.sqrt(jnp.sum(p**2) + 1e-30) - b
    if shape == "box":
        return b * jnp.sum((p / b) ** BOX_POWER) ** (1.0 / BOX_POWER) - b
    return spline_distance(obj["points"], p[:2])


def boundary(shape: str, s, obj):
    """(g_pt, outward normal) at parameter s of the horizontal section's boundary (2-vectors)."""
    b = obj["half_size"]
    if shape == "sphere":
        a = 2 * jnp.pi * s
        n = jnp.stack([jnp.cos(a), jnp.sin(a)])
        return b * n, n
    if shape == "box":
        # perimeter 8b counter-clockwise from (b, 0): faces +x, +y, −x, −y, each 2b long
        u = jnp.mod(8 * s + 1, 8)           # from the corner (b, −b)
        face = jnp.clip(jnp.floor(u / 2), 0, 3).astype(int)
        w = u - 2 * face - 1                 # −1..1 along the face
        normals = jnp.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
        n = normals[face]
        t = jnp.stack([-n[1], n[0]])
        return b * (n + w * t), n
    m = obj["points"].shape[0]
    c, dc, _ = spline_eval(obj["points"], m * s)
    return c, _outward(dc)


def surface_point(shape: str, s, obj, dim: int):
    """(g_pt, n_b) in the body frame of dimension dim: the contact point and the push direction (inward normal)."""
    g, out = boundary(shape, s, obj)
    if dim == 3:
        g, out = jnp.append(g, 0.0), jnp.append(out, 0.0)
    return g, -out


def ray_parameter(shape: str, direction) -> float:
    """s of the boundary point hit by the ray from the centre along the planar `direction` (box, sphere)."""
    d = np.asarray(direction, float)[:2]
    a = float(np.arctan2(d[1], d[0]))
    if shape == "sphere":
        return (a / (2 * np.pi)) % 1.0
    q = d / np.max(np.abs(d))                # on the unit square's boundary
    face = int(np.argmax([q[0], q[1], -q[0], -q[1]]))
    n = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]][face], float)
    w = q @ np.array([-n[1], n[0]])
    return ((2 * face + 1 + w - 1) / 8.0) % 1.0
