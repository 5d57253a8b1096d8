"""Sparsity patterns read off the jaxpr (solvers.sparsity) against dense derivatives and the sampled patterns."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from solvers import sparsity
from solvers.nlp import Kernels

N = 8
MASK = np.array([1.0, 0.0, 2.0, 0.0, 0.0, 3.0, 0.0, 1.0])
SELECT = np.array([[0, 1, 0, 0, 1, 0, 0, 1]], bool)
ROWS = np.array([[1.0, 0, 0, 0, 0, 0, 0, 2.0], [0, 0, 0, 3.0, 0, 0, 0, 0]])


def sample(z, p):
    """Most rules at once: products, quotients, nonlinear unary maps, constant masks and predicates,
    gathers and slices at constant indices, a constant sparse matrix, reductions, a product with a
    parameter that is zero, and an inner jit."""
    w = p["w"]
    a = z[0] * z[1] + jnp.sin(z[2]) + z[3] ** 2 + 4.0 * z[4]
    b = MASK * z                                     # zeros of a constant drop dependencies
    c = jnp.where(SELECT[0], z, z[::-1] ** 3)        # a constant predicate picks one branch per element
    d = ROWS @ z                                     # a constant sparse matrix
    e = z[jnp.array([5, 5, 2])] / (1.0 + z[jnp.array([6, 0, 1])] ** 2)
    f = p["zero"] * jnp.exp(z[7]) * z[6] / jnp.sqrt(z[5] ** 2 + 1.0)  # a parameter that is zero: no term
    g = jax.jit(lambda v: jnp.cumsum(v[:3] * w))(z)
    h = jnp.concatenate([jnp.sum(z[:2] * z[2:4], keepdims=True), jnp.max(jnp.abs(z[4:6]), keepdims=True)])
    return a, jnp.concatenate([b, c, d, e, f[None], g, h])


PARAMS = {"w": jnp.asarray(2.0), "zero": jnp.asarray(0.0)}


def dense(fn, z, p):
    """Dense Jacobians of the outputs and the Hessian of a random weighting of them, at z."""
    outs = jax.eval_shape(fn, z, p)
    jac = [np.atleast_2d(np.asarray(jax.jit(jax.jacfwd(lambda v, i=i: fn(v, p)[i]))(z))) for i in range(len(outs))]
    rng = np.random.default_rng(0)
    weights = [jnp.asarray(rng.standard_normal(o.shape)) for o in outs]
    lag = lambda v: sum(jnp.sum(wt * o) for wt, o in zip(weights, fn(v, p)))   # noqa: E731
    return jac, np.asarray(jax.jit(jax.hessian(lag))(z))


def test_the_patterns_are_the_nonzeros_of_dense_derivatives_at_random_points():
    (ja, jb), h = sparsity.patterns(sample, N, jnp.zeros(N), PARAMS)
    assert ja.shape == (N,) and jb.shape == (N + N + 2 + 3 + 1 + 3 + 2, N) and h.shape == (N, N)
    seen_j, seen_h = np.zeros(jb.shape, bool), np.zeros(h.shape, bool)
    seen_a = np.zeros(N, bool)
    rng = np.random.default_rng(1)
    for _ in range(3):
        (da, db), dh = dense(sample, jnp.asarray(rng.uniform(0.5, 1.5, N)), PARAMS)
        seen_a |= da[0] != 0
        seen_j |= db != 0
        seen_h |= dh != 0
    np.testing.assert_array_equal(ja, seen_a)
    np.testing.assert_array_equal(jb, seen_j)          # exact: no entry missing, none extra
    np.testing.assert_array_equal(h, seen_h)
    assert not jb[2 * N + 5].any()                     # the term times the zero parameter
    assert h[0, 1] and h[2, 2] and not h[3, 4] and not h[6, 7]     # no pair through the zero parameter


def test_a_nonzero_parameter_keeps_its_terms():
    (_, jb), h = sparsity.patterns(sample, N, jnp.zeros(N), {**PARAMS, "zero": jnp.asarray(0.5)})
    np.testing.assert_array_equal(np.flatnonzero(jb[2 * N + 5]), [5, 6, 7])
    assert h[5, 6] and h[6, 7] and h[7, 7]


def test_indices_from_the_variables_have_no_rule():
    def gather_by_value(z, p):
        return (z[jnp.clip(jnp.floor(z[0]).astype(int), 0, N - 1)] * p["w"],)
    with pytest.raises(sparsity.Unsupported, match="indices"):
        sparsity.patterns(gather_by_value, N, jnp.zeros(N), PARAMS)


def test_a_loop_has_no_rule_and_kernels_fall_back_to_sampling():
    def looped(x, p):
        return jax.lax.fori_loop(0, 3, lambda i, v: v * x[0], x[1]) + x[2]

    def eq(x, p):
        return jnp.stack([x[0] * x[1], x[2] ** 2])

    with pytest.raises(sparsity.Unsupported, match="scan"):
        sparsity.patterns(lambda z, p: (looped(z, p),), 3, jnp.zeros(3), PARAMS)
    k = Kernels(looped, eq, None, 3, PARAMS, np.ones(3), np.ones(3))
    assert sorted(zip(k.je.rows.tolist(), k.je.cols.tolist())) == [(0, 0), (0, 1), (1, 2)]
    assert sorted(zip(k.h.rows.tolist(), k.h.cols.tolist())) == [(0, 0), (0, 1), (1, 1), (2, 2)]


@pytest.mark.parametrize("fixture", ["halt_push"])
def test_a_transcription_has_the_sampled_patterns(fixture, request):
    """The planners' patterns (read off the jaxpr) equal the nonzeros of dense derivatives at random points
    (rolling friction: the planner built to take it, at μ_r ≠ 0)."""
    planner, task = request.getfixturevalue(fixture)
    k = planner.nlp.kernels
    params = planner.build.tr.pattern_params(task)
    s = np.asarray(planner.nlp.s)
    lo, hi, guess, _ = planner.build.split(planner.build.start(params))
    je, ji, h = k._sampled(params, jnp.asarray(s), jnp.asarray(guess) / s, k.m_eq, k.m_in, seed=0)
    h = np.triu(h | h.T | np.eye(k.n, dtype=bool))
    for mask, pattern in ((je, k.je), (ji, k.ji), (h, k.h)):
        found = np.zeros(mask.shape, bool)
        found[pattern.rows, pattern.cols] = True
        np.testing.assert_array_equal(found, mask)
