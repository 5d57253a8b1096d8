"""Sparse Jacobians and Hessians from a few JAX products, by colouring the sparsity pattern.

Columns that share no row get one colour and one forward-mode product (Curtis–Powell–Reid).
For the Hessian, the few dense rows/columns (step lengths, α: they touch every knot) get a
product of their own and every entry touching them is read from those by symmetry; the
other columns are coloured on the remaining rows.  For a transcription this turns n ≈ 650
products into ~45 (Jacobian) and ~25 (Hessian).
"""
from __future__ import annotations

import jax
import numpy as np
import scipy.sparse as sp


def _greedy(conflict: sp.csr_matrix, order) -> np.ndarray:
    n = conflict.shape[0]
    color = np.full(n, -1, dtype=int)
    for c in order:
        nb = conflict.indices[conflict.indptr[c]:conflict.indptr[c + 1]]
        used = set(color[nb][color[nb] >= 0].tolist())
        k = 0
        while k in used:
            k += 1
        color[c] = k
    return color


def _seeds(color, n):
    S = np.zeros((n, int(color.max(initial=-1)) + 1))
    S[np.arange(n), color] = 1.0
    return S


class JacobianColoring:
    """Recover J (m, n) at pattern (rows, cols) from J @ S for a colouring seed matrix S."""

    def __init__(self, rows, cols, shape, color=None):
        """color: the colour of each column from an earlier colouring of this pattern (none: found here)."""
        m, n = shape
        if color is None:
            pat = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=shape)
            conflict = (pat.T @ pat).tocsr()
            deg = np.diff(conflict.indptr)
            color = _greedy(conflict, np.argsort(-deg, kind="stable"))
        self.color = np.asarray(color)
        self.seeds = _seeds(self.color, n)      # NumPy: a constant of the traced products
        self.rows, self.cols = np.asarray(rows), np.asarray(cols)
        self.n_colors = self.seeds.shape[1]

    def __call__(self, fun, z):
        """Values of ∂fun/∂z at the pattern, from n_colors JVPs."""
        jvp = lambda s: jax.jvp(fun, (z,), (s,))[1]
        JS = jax.vmap(jvp, in_axes=1, out_axes=1)(self.seeds)
        return JS[self.rows, self.color[self.cols]]


def _hessian_colors(rows, cols, n, dense_threshold):
    """(colour per column, dense-column mask) of a symmetric pattern given by its upper triangle."""
    full = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    full = ((full + full.T) > 0).astype(float).tocsr()
    deg = np.diff(full.indptr)
    thr = dense_threshold if dense_threshold is not None else max(32, 4 * int(np.median(deg)))
    dense = deg > thr
    sparse_rows = sp.diags((~dense).astype(float)) @ full
    conflict = (sparse_rows.T @ sparse_rows).tocsr()
    color = np.full(n, -1)
    idx = np.flatnonzero(~dense)
    sub = conflict[idx][:, idx].tocsr()
    if len(idx):
        color[idx] = _greedy(sub, np.argsort(-np.diff(sub.indptr), kind="stable"))
    k0 = int(color.max(initial=-1)) + 1
    color[dense] = k0 + np.arange(int(dense.sum()))
    return color, dense


class HessianColoring:
    """Recover a symmetric H at an upper-triangle pattern from H @ S (Hessian-vector products)."""

    def __init__(self, rows, cols, n, dense_threshold=None, color=None, dense=None):
        """color, dense: the colours and dense-column mask of an earlier colouring of this pattern
        (none: found here)."""
        rows, cols = np.asarray(rows), np.asarray(cols)
        if color is None or dense is None:
            color, dense = _hessian_colors(rows, cols, n, dense_threshold)
        self.color, self.dense = np.asarray(color), np.asarray(dense, dtype=bool)
        dense = self.dense
        self.seeds = _seeds(color, n)
        self.n_colors = self.seeds.shape[1]
        # each entry (r, c): read row `a` of the product of column `b`'s colour
        use_c = dense[cols] | ~dense[rows]       # column c is dense, or row r is a sparse row
        self.read_row = np.where(use_c, rows, cols)
        self.read_col = np.where(use_c, cols, rows)

    def __call__(self, grad_fun, z):
        """Values of ∇²(scalar whose gradient is grad_fun) at the pattern, from n_colors HVPs."""
        hvp = lambda s: jax.jvp(grad_fun, (z,), (s,))[1]
        HS = jax.vmap(hvp, in_axes=1, out_axes=1)(self.seeds)
        return HS[self.read_row, self.color[self.read_col]]
