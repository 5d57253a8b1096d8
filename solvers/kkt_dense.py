"""Reduced KKT systems M = P + diag(d) + Aᵀ diag(w) A by a dense Cholesky: for small, generic QPs."""
from __future__ import annotations

import jax.numpy as jnp
import jax.scipy.linalg as jsl

from .coo import COO


class DenseKKT:
    """`factor(...)` → (factor, ok); `solve(factor, rhs)`; ok is False when M is not positive definite."""

    def __init__(self, P: COO, A: COO):
        self.P, self.A = P, A

    def factor(self, p_data, a_data, w, diag):
        n = self.P.shape[0]
        Ad = self.A.dense(a_data)
        M = self.P.dense(p_data) + jnp.diag(jnp.broadcast_to(diag, (n,))) + (Ad.T * w) @ Ad
        L = jnp.linalg.cholesky(M)
        return L, jnp.all(jnp.isfinite(L))

    @staticmethod
    def solve(L, rhs):
        return jsl.cho_solve((L, True), rhs)
