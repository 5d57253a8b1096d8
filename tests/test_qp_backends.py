"""Both QP back-ends on the same QPs: random convex QPs against the osqp library at tight
tolerances, and infeasible / unbounded QPs detected.  Plus the block-banded KKT factorisation
against the dense one, and the jax back-end under vmap."""
import jax
import jax.numpy as jnp
import numpy as np
import osqp
import pytest
import scipy.sparse as sp

import solvers  # noqa: F401  (x64)
from solvers.coo import COO
from solvers.kkt_block import BlockKKT
from solvers.kkt_dense import DenseKKT
from solvers.qp_jax import STATUS, JaxQP
from solvers.qp_osqp import OSQPBackend


def _jax_solve(Pu, A, q, l, u):
    qp = JaxQP(COO(Pu.row, Pu.col, Pu.shape, True), COO(A.row, A.col, A.shape))
    out = jax.jit(qp.solve)(jnp.asarray(Pu.data), jnp.asarray(q), jnp.asarray(A.data), jnp.asarray(l), jnp.asarray(u))
    return np.asarray(out.x), np.asarray(out.y), STATUS[int(out.status)]


def _osqp_solve(Pu, A, q, l, u):
    b = OSQPBackend(Pu.row, Pu.col, A.row, A.col, Pu.shape[0], A.shape[0])
    s = b.solve(q, l, u, Pu.data, A.data)
    return s.x, s.y, s.status


BACKENDS = {"jax": _jax_solve, "osqp": _osqp_solve}


def random_qp(rng, n=25, m=35, n_eq=5):
    M = sp.random(n, n, density=0.3, random_state=rng.integers(1 << 30))
    Pu = sp.triu(M @ M.T + 1e-2 * sp.eye(n)).tocoo()
    A = sp.random(m, n, density=0.3, random_state=rng.integers(1 << 30)).tocoo()
    q = rng.standard_normal(n)
    l, u = -rng.uniform(0, 1, m), rng.uniform(0, 1, m)
    l[:n_eq] = u[:n_eq]
    return Pu, A, q, l, u


def reference(Pu, A, q, l, u):
    s = osqp.OSQP()
    s.setup(sp.csc_matrix(Pu), q, sp.csc_matrix(A), l, u, verbose=False, eps_abs=1e-10, eps_rel=1e-10,
            polishing=True, max_iter=100000)
    r = s.solve(raise_error=False)
    assert r.info.status == "solved"
    return r.x, r.y, r.info.obj_val


@pytest.mark.parametrize("backend", sorted(BACKENDS))
@pytest.mark.parametrize("seed", range(4))
def test_random_convex_qp_matches_osqp(backend, seed):
    rng = np.random.default_rng(seed)
    Pu, A, q, l, u = random_qp(rng)
    x_ref, y_ref, obj_ref = reference(Pu, A, q, l, u)
    x, y, status = BACKENDS[backend](Pu, A, q, l, u)
    assert status == "solved"
    P = (Pu + sp.triu(Pu, 1).T).toarray()
    obj = 0.5 * x @ P @ x + q @ x
    assert abs(obj - obj_ref) <= 1e-6 * (1 + abs(obj_ref))
    np.testing.assert_allclose(x, x_ref, atol=1e-5)
    np.testing.assert_allclose(y, y_ref, atol=1e-4)
    Ax = A @ x
    assert np.all(Ax >= l - 1e-6) and np.all(Ax <= u + 1e-6)


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_infeasible_qp_detected(backend):
    n = 8
    Pu = sp.triu(sp.eye(n)).tocoo()
    A = sp.coo_matrix(np.vstack([np.ones(n), np.ones(n)]))
    _, _, status = BACKENDS[backend](Pu, A, np.ones(n), np.array([1.0, -np.inf]), np.array([np.inf, 0.0]))
    assert status == "infeasible"


@pytest.mark.parametrize("backend", sorted(BACKENDS))
def test_unbounded_qp_detected(backend):
    Pu = sp.coo_matrix(([1.0], ([1], [1])), shape=(2, 2))
    A = sp.coo_matrix(np.eye(2))
    _, _, status = BACKENDS[backend](Pu, A, np.array([1.0, 0.0]), np.array([-np.inf, -1.0]), np.array([np.inf, 1.0]))
    assert status == "unbounded"


def _banded(rng, K=6, b=4, G=2, rows_per_block=5):
    n = K * b + G
    pr, pc = [], []
    for k in range(K):
        for i in range(b):
            for j in range(i, b):
                if i == j or rng.random() < 0.4:
                    pr.append(k * b + i), pc.append(k * b + j)
            if k + 1 < K and rng.random() < 0.3:
                pr.append(k * b + i), pc.append((k + 1) * b + rng.integers(b))
            if rng.random() < 0.3:
                pr.append(k * b + i), pc.append(K * b + rng.integers(G))
    pr += list(range(K * b, n)); pc += list(range(K * b, n))
    ar, ac, m = [], [], 0
    for k in range(K):
        for _ in range(rows_per_block):
            cols = set(k * b + rng.choice(b, 2))
            if k + 1 < K:
                cols |= set((k + 1) * b + rng.choice(b, 1))
            if rng.random() < 0.3:
                cols.add(K * b + rng.integers(G))
            ar += [m] * len(cols); ac += sorted(cols); m += 1
    ar.append(m); ac.append(n - 1); m += 1               # a row on a global only
    P = COO(np.array(pr), np.array(pc), (n, n), True)
    A = COO(np.array(ar), np.array(ac), (m, n))
    return P, A, K, b


@pytest.mark.parametrize("unroll", [1, 4, 6])
def test_block_kkt_equals_dense_and_detects_indefinite(unroll):
    rng = np.random.default_rng(0)
    P, A, K, b = _banded(rng)
    pd = jnp.asarray(rng.standard_normal(len(P.rows)))
    ad = jnp.asarray(rng.standard_normal(len(A.rows)))
    w = jnp.asarray(rng.uniform(0.1, 10, A.shape[0]))
    rhs = jnp.asarray(rng.standard_normal(P.shape[0]))
    blk, den = BlockKKT(P, A, K, b, unroll=unroll), DenseKKT(P, A)
    shift = 1.0 + float(jnp.max(jnp.abs(jnp.linalg.eigvalsh(P.dense(pd)))))
    fb, okb = jax.jit(lambda: blk.factor(blk.ops(pd, ad), w, shift))()
    fd, okd = den.factor(den.ops(pd, ad), w, shift)
    assert bool(okb) and bool(okd)
    np.testing.assert_allclose(blk.solve(fb, rhs), den.solve(fd, rhs), rtol=1e-10, atol=1e-12)
    M = P.dense(pd) + shift * jnp.eye(P.shape[0]) + (A.dense(ad).T * w) @ A.dense(ad)
    np.testing.assert_allclose(M @ blk.solve(fb, rhs), rhs, atol=1e-9)
    _, ok = blk.factor(blk.ops(pd, ad), w * 0, -shift)
    assert not bool(ok)


def test_block_kkt_rejects_a_non_banded_pattern():
    P = COO(np.array([0, 0]), np.array([0, 9]), (10, 10), True)
    A = COO(np.array([0]), np.array([0]), (1, 10))
    with pytest.raises(ValueError, match="block"):
        BlockKKT(P, A, 5, 2)


@pytest.mark.parametrize("inverse", [False, True])
def test_jax_qp_under_vmap_with_the_block_kkt(inverse):
    """Batched (the refactorisation a branch on any member's ρ change), by the factor or its explicit inverse."""
    rng = np.random.default_rng(3)
    P, A, K, b = _banded(rng)
    n, m = P.shape[0], A.shape[0]
    Pd = P.dense(jnp.asarray(rng.standard_normal(len(P.rows))))
    shift = 1e-2 - min(0.0, float(jnp.min(jnp.linalg.eigvalsh(Pd))))
    pd = Pd[P.rows, P.cols] + jnp.where(P.rows == P.cols, shift, 0.0)
    ad = jnp.asarray(rng.standard_normal(len(A.rows)))
    qp = JaxQP(P, A, BlockKKT(P, A, K, b), inverse=inverse)
    qs = jnp.asarray(rng.standard_normal((4, n)))
    l, u = -jnp.ones(m), jnp.ones(m)
    out = jax.jit(jax.vmap(qp.solve, in_axes=(None, 0, None, None, None)))(pd, qs, ad, l, u)
    Pu = sp.coo_matrix((np.asarray(pd), (P.rows, P.cols)), shape=(n, n))
    Asp = sp.coo_matrix((np.asarray(ad), (A.rows, A.cols)), shape=(m, n))
    for i in range(4):
        assert STATUS[int(out.status[i])] == "solved"
        x_ref, _, _ = reference(Pu, Asp, np.asarray(qs[i]), np.asarray(l), np.asarray(u))
        np.testing.assert_allclose(out.x[i], x_ref, atol=1e-5)


def test_block_operators_equal_the_coo_products():
    rng = np.random.default_rng(5)
    P, A, K, b = _banded(rng)
    pd = jnp.asarray(rng.standard_normal(len(P.rows)))
    ad = jnp.asarray(rng.standard_normal(len(A.rows)))
    blk = BlockKKT(P, A, K, b)
    ops = blk.ops(pd, ad)
    x, y = jnp.asarray(rng.standard_normal(P.shape[0])), jnp.asarray(rng.standard_normal(A.shape[0]))
    np.testing.assert_allclose(blk.pmv(ops, x), P.dense(pd) @ x, atol=1e-12)
    np.testing.assert_allclose(blk.amv(ops, x), A.dense(ad) @ x, atol=1e-12)
    np.testing.assert_allclose(blk.armv(ops, y), A.dense(ad).T @ y, atol=1e-12)


@pytest.mark.parametrize("kind", ["block", "dense"])
def test_equilibration_operators(kind):
    rng = np.random.default_rng(6)
    P, A, K, b = _banded(rng)
    pd = jnp.asarray(rng.standard_normal(len(P.rows)))
    ad = jnp.asarray(rng.standard_normal(len(A.rows)))
    kkt = BlockKKT(P, A, K, b) if kind == "block" else DenseKKT(P, A)
    d, e = jnp.asarray(rng.uniform(0.5, 2, P.shape[0])), jnp.asarray(rng.uniform(0.5, 2, A.shape[0]))
    ops = kkt.scale(kkt.ops(pd, ad), d, e, 0.3)
    Pd, Ad = 0.3 * d[:, None] * P.dense(pd) * d[None, :], e[:, None] * A.dense(ad) * d[None, :]
    x = jnp.asarray(rng.standard_normal(P.shape[0]))
    np.testing.assert_allclose(kkt.pmv(ops, x), Pd @ x, atol=1e-12)
    np.testing.assert_allclose(kkt.amv(ops, x), Ad @ x, atol=1e-12)
    cols, rows = kkt.absmax(ops)
    np.testing.assert_allclose(cols, np.maximum(np.abs(Pd).max(0), np.abs(Ad).max(0)), atol=1e-14)
    np.testing.assert_allclose(rows, np.abs(Ad).max(1), atol=1e-14)
