"""QDLDL's C routines on a fixed ordering (solvers.ldl) against dense linear algebra and qdldl.Solver."""
import numpy as np
import pytest
import qdldl
import scipy.sparse as sp

from solvers import convexify, ldl


def _kkt(rng, n, m, zero_fraction=0.3):
    """A random KKT-like symmetric indefinite matrix and its upper triangle, with explicit zeros."""
    H = sp.random(n, n, density=0.15, random_state=rng).toarray()
    H = H + H.T + np.diag(rng.uniform(0.5, 2.0, n))
    A = sp.random(m, n, density=0.2, random_state=rng).toarray() + np.eye(m, n)
    K = np.block([[H, A.T], [A, -1e-3 * np.eye(m)]])
    rows, cols = np.nonzero(np.triu(K))                               # the pattern ...
    values = np.triu(K)[rows, cols]
    values[(rng.random(len(values)) < zero_fraction) & (rows != cols)] = 0.0   # ... with values that vanish on it
    upper = sp.csc_matrix((values, (rows, cols)), shape=K.shape)
    upper.sort_indices()
    kept = upper.toarray()
    return kept + np.triu(kept, 1).T, upper, (rows, cols)


@pytest.mark.skipif(ldl._routines() is None, reason="this qdldl build exports no C routines")
def test_pivot_signs_and_solves_match_dense_algebra_on_one_pattern():
    rng = np.random.default_rng(3)
    K0, upper0, (rows, cols) = _kkt(rng, 30, 12, zero_fraction=0.0)
    pattern = ldl.Pattern.load(upper0)
    for trial in range(5):
        values = np.triu(K0)[rows, cols] * rng.uniform(0.5, 1.5, len(rows))
        values[(rng.random(len(values)) < 0.3) & (rows != cols)] = 0.0      # explicit zeros on the same pattern
        upper = sp.csc_matrix((values, (rows, cols)), shape=K0.shape)
        upper.sort_indices()
        assert np.array_equal(upper.indices, upper0.indices)
        K = upper.toarray() + np.triu(upper.toarray(), 1).T
        eig = np.linalg.eigvalsh(K)
        assert pattern.factorise(upper) == int(np.sum(eig > 0))
        b = rng.standard_normal(K.shape[0])
        np.testing.assert_allclose(pattern.solve(b), np.linalg.solve(K, b), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(pattern.solve(b), qdldl.Solver(upper, upper=True).solve(b), rtol=1e-9, atol=1e-9)


@pytest.mark.skipif(ldl._routines() is None, reason="this qdldl build exports no C routines")
def test_a_zero_pivot_is_a_breakdown_not_an_inertia():
    upper = sp.csc_matrix((np.array([0.0, 1.0, 0.0]), np.array([0, 0, 1]), np.array([0, 1, 3])), shape=(2, 2))
    pattern = ldl.Pattern(ldl._routines(), upper, np.arange(2))   # no reordering: the first pivot is 0
    assert pattern.factorise(upper) == -1
    factor = convexify.Factor()
    factor._pattern = pattern
    assert factor.positive_pivots(upper) == (-1, None)
    assert factor.factorise(upper) is None


def test_factor_falls_back_to_qdldl_solver_on_another_pattern():
    rng = np.random.default_rng(4)
    K1, upper1, _ = _kkt(rng, 20, 8)
    K2, upper2, _ = _kkt(rng, 20, 8)
    factor = convexify.Factor()
    pos1, fac1 = factor.positive_pivots(upper1)
    pos2, fac2 = factor.positive_pivots(upper2)                   # a different pattern of the same size
    for K, pos, fac in ((K1, pos1, fac1), (K2, pos2, fac2)):
        assert pos == int(np.sum(np.linalg.eigvalsh(K) > 0))
    b = rng.standard_normal(K2.shape[0])
    np.testing.assert_allclose(fac2.solve(b), np.linalg.solve(K2, b), rtol=1e-9, atol=1e-9)
