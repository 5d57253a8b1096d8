"""Surfaces: the closed cubic spline against a dense polygon of the same curve and the exact circle; box and sphere."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxto.problem import surfaces


def _polygon_distance(poly, p):
    """Signed distance and outward normal of p to a closed ccw polygon (numpy; sign by winding)."""
    a, b = poly, np.roll(poly, -1, 0)
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, 1) / np.sum(ab * ab, 1), 0, 1)
    q = a + t[:, None] * ab
    dist = np.linalg.norm(p - q, axis=1)
    k = np.argmin(dist)
    x, y = poly[:, 0] - p[0], poly[:, 1] - p[1]
    winding = np.sum(np.arctan2(x * np.roll(y, -1) - np.roll(x, -1) * y, x * np.roll(x, -1) + y * np.roll(y, -1)))
    sign = -1.0 if abs(winding) > np.pi else 1.0
    return sign * dist[k], sign * (p - q[k]) / dist[k]


def _query_points(rng, n, scale):
    return rng.uniform(-scale, scale, (n, 2))


@pytest.fixture(scope="module")
def blob():
    """A smooth non-circular closed curve: 9 points of a wobbly ellipse, counter-clockwise."""
    a = 2 * np.pi * np.arange(9) / 9
    r = 0.1 + 0.02 * np.cos(3 * a)
    return jnp.asarray(np.stack([1.3 * r * np.cos(a), r * np.sin(a)], 1))


def _batched(shape, obj):
    """Jitted, vmapped d(p) and ∇d(p) over query points (one compilation per test)."""
    return jax.jit(jax.vmap(jax.value_and_grad(lambda p: surfaces.signed_distance(shape, p, obj))))


def test_spline_distance_and_normal_match_a_dense_polygon(blob):
    dense = np.asarray(surfaces.spline_eval(blob, jnp.arange(9 * 4000) / 4000.0)[0])
    e = np.roll(dense, -1, 0) - dense
    e1 = np.roll(e, -1, 0)
    turn = np.max(np.abs(np.arctan2(e[:, 0] * e1[:, 1] - e[:, 1] * e1[:, 0], np.sum(e * e1, 1))))
    pts = _query_points(np.random.default_rng(1), 40, 0.25)
    d, n = map(np.asarray, _batched("spline", {"points": blob, "half_size": 0.1})(jnp.asarray(pts)))
    checked = 0
    for p, d_p, n_p in zip(pts, d, n):
        d_ref, n_ref = _polygon_distance(dense, p)
        if abs(d_ref) < 5e-3:        # keep away from the curve, where the polygon's normal is ill-defined
            continue
        checked += 1
        assert abs(d_p - d_ref) < 1e-7
        # a polygon's normal is its edge's: off the curve's by up to the turning angle of one edge
        assert np.linalg.norm(n_p - n_ref) <= turn
    assert checked >= 30


def test_spline_through_circle_samples_is_the_circle_to_the_interpolation_bound():
    R, m = 0.1, 24
    a = 2 * np.pi * np.arange(m) / m
    obj = {"points": jnp.asarray(np.stack([R * np.cos(a), R * np.sin(a)], 1)), "half_size": R}
    bound = 5 / 384 * R * (2 * np.pi / m) ** 4          # cubic-spline interpolation error, f'''' = R
    dist = _batched("spline", obj)
    pts = _query_points(np.random.default_rng(2), 30, 0.3)
    d, n = map(np.asarray, dist(jnp.asarray(pts)))
    r = np.linalg.norm(pts, axis=1)
    assert np.max(np.abs(d - (r - R))) < bound
    assert np.max(np.linalg.norm(n - pts / r[:, None], axis=1)) < 100 * bound / R
    s = jnp.linspace(0, 1, 7, endpoint=False)            # g_pt on the curve, normal radial
    g, n_in = jax.jit(jax.vmap(lambda u: surfaces.surface_point("spline", u, obj, 2)))(s)
    d_g = np.asarray(dist(g)[0])
    g, n_in = np.asarray(g), np.asarray(n_in)
    assert np.max(np.abs(d_g)) < 1e-12
    assert np.max(np.abs(np.linalg.norm(g, axis=1) - R)) < bound
    np.testing.assert_allclose(-n_in, g / np.linalg.norm(g, axis=1, keepdims=True), atol=100 * bound / R)


def test_box_and_sphere_points_lie_on_their_surfaces():
    obj = {"half_size": 0.1}
    for shape, params in (("box", (0.0, 0.03, 0.25, 0.28, 0.52, 0.7)), ("sphere", (0.0, 0.1, 0.3, 0.6, 0.9))):
        g, n_in = jax.vmap(lambda u: surfaces.surface_point(shape, u, obj, 3))(jnp.asarray(params))
        d = jax.vmap(lambda p: surfaces.signed_distance(shape, p, obj))     # the box: the middle half of its faces
        assert np.max(np.abs(np.asarray(d(g)))) < 1e-12
        assert np.max(np.abs(np.asarray(d(g - 0.01 * n_in)) - 0.01)) < 1e-9
    # near its corners the box's superellipsoid stays within 2 % of b of the face
    g, _ = jax.vmap(lambda u: surfaces.surface_point("box", u, obj, 2))(jnp.linspace(0, 1, 41))
    d = np.asarray(jax.vmap(lambda p: surfaces.signed_distance("box", p, obj))(g))
    assert np.all(d >= 0) and np.all(d < 0.02 * 0.1)
    # the ray parameter inverts the box's perimeter parameterisation
    for s in (0.02, 0.25, 0.4, 0.7):
        g, _ = surfaces.surface_point("box", s, obj, 2)
        assert abs(surfaces.ray_parameter("box", np.asarray(g)) - s) < 1e-12
    # the box's distance is the face's in front of the face's middle
    assert abs(float(surfaces.signed_distance("box", jnp.array([0.0, 0.35, 0.0]), obj)) - 0.25) < 1e-15
