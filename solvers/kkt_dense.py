"""Reduced KKT systems M = P + diag(d) + Aᵀ diag(w) A by a dense Cholesky: for small, generic QPs.

The interface shared with `kkt_block`: `ops(p_data, a_data)` → operators built once per QP;
`pmv`, `amv`, `armv` products with them; `factor(ops, w, diag)` → (factor, ok), ok False when M
is not positive definite; `solve(factor, rhs)`.
"""
from __future__ import annotations

import jax.numpy as jnp
import jax.scipy.linalg as jsl

from solvers.coo import COO


class DenseKKT:
    def __init__(self, P: COO, A: COO):
        self.P, self.A = P, A

    def ops(self, p_data, a_data):
        return self.P.dense(p_data), self.A.dense(a_data)

    @staticmethod
    def pmv(ops, x):
        return ops[0] @ x

    @staticmethod
    def amv(ops, x):
        return ops[1] @ x

    @staticmethod
    def armv(ops, y):
        return ops[1].T @ y

    @staticmethod
    def scale(ops, d, e, c):
        P, A = ops
        return c * P * d[:, None] * d[None, :], A * e[:, None] * d[None, :]

    @staticmethod
    def absmax(ops):
        P, A = ops
        return jnp.maximum(jnp.max(jnp.abs(P), axis=0), jnp.max(jnp.abs(A), axis=0, initial=0.0)), \
            jnp.max(jnp.abs(A), axis=1, initial=0.0)

    def factor(self, ops, w, diag):
        P, A = ops
        n = P.shape[0]
        L = jnp.linalg.cholesky(P + jnp.diag(jnp.broadcast_to(diag, (n,))) + (A.T * w) @ A)
        return L, jnp.all(jnp.isfinite(L))

    @staticmethod
    def solve(L, rhs):
        return jsl.cho_solve((L, True), rhs)
