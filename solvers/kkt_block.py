"""Reduced KKT systems M = P + diag(d) + Aᵀ diag(w) A with the block structure of a transcription.

Variables are K blocks of size b (the knots) followed by G globals (step lengths, α).  When every
row of A and every entry of P touches at most two consecutive blocks plus globals, M is
block-tridiagonal with a dense border (an arrowhead), and its Cholesky factor is found by one
scan over the blocks: O(K b³) instead of O((K b)³).  Ordering: for block k the factor has the
diagonal block C_k, the block E_k below it and the border row F_k;  C_k C_kᵀ = D_k − E_{k−1}E_{k−1}ᵀ,
E_k = L_k C_k⁻ᵀ, F_k = (B_kᵀ − F_{k−1}E_{k−1}ᵀ) C_k⁻ᵀ, and C_g C_gᵀ = G − Σ F_k F_kᵀ.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from solvers.coo import COO


def _tri(a, b, lower=True, trans=False):
    return jsl.solve_triangular(a, b, lower=lower, trans=1 if trans else 0)


class BlockKKT:
    """The interface of `DenseKKT` (ops, pmv, amv, armv, factor, solve) on the block structure."""

    def __init__(self, P: COO, A: COO, blocks: int, size: int, unroll: int = 1):
        """unroll: block steps per iteration of the scans (`lax.scan`'s unroll; K: straight-line code,
        no loop, which on a GPU saves a loop condition read back per step at the price of compile time)."""
        n = P.shape[0]
        K, b = blocks, size
        G = n - K * b
        if G < 0:
            raise ValueError(f"blocks: {K} blocks of {b} exceed the {n} variables")
        self.P, self.A, self.K, self.b, self.G = P, A, K, b, G
        self.unroll = max(1, min(int(unroll), K))
        blk = lambda c: np.where(c < K * b, c // b, -1)
        # --- P entries → flat positions in a buffer [D (K,b,b) | L (K,b,b) | B (K,b,G) | Gg (G,G)]
        oD, oL, oB, oG = 0, K * b * b, 2 * K * b * b, 2 * K * b * b + K * b * G
        self._buf = oG + G * G
        src, dst = [], []
        for e, (r, c) in enumerate(zip(P.rows, P.cols)):
            r, c = (r, c) if r <= c else (c, r)
            kr, kc = blk(r), blk(c)
            if kr >= 0 and kc >= 0:
                if kr == kc:
                    pos = [oD + (kr * b + r % b) * b + c % b] + ([oD + (kr * b + c % b) * b + r % b] if r != c else [])
                elif kc == kr + 1:
                    pos = [oL + (kr * b + c % b) * b + r % b]
                else:
                    raise ValueError(f"P entry ({r}, {c}) couples blocks {kr} and {kc}: not block-tridiagonal")
            elif kr >= 0:
                pos = [oB + (kr * b + r % b) * G + (c - K * b)]
            else:
                g1, g2 = r - K * b, c - K * b
                pos = [oG + g1 * G + g2] + ([oG + g2 * G + g1] if g1 != g2 else [])
            src += [e] * len(pos)
            dst += pos
        self._p_src, self._p_dst = np.asarray(src, int), np.asarray(dst, int)
        self._offs = (oD, oL, oB, oG)
        # --- rows of A → a home block; entries → local columns [block k | block k+1 | globals]
        m = A.shape[0]
        home = np.full(m, K * 2, dtype=int)
        bk = blk(np.asarray(A.cols))
        for r, k in zip(A.rows, bk):
            if k >= 0:
                home[r] = min(home[r], k)
        home[home == K * 2] = 0
        for r, c, k in zip(A.rows, A.cols, bk):
            if k >= 0 and k - home[r] > 1:
                raise ValueError(f"row {r} of A spans blocks {home[r]}..{k}: not block-banded")
        slot = np.zeros(m, dtype=int)
        counts = np.zeros(K, dtype=int)
        for r in range(m):
            slot[r] = counts[home[r]]
            counts[home[r]] += 1
        self.rmax = max(1, int(counts.max(initial=0)))
        self._row_home, self._row_slot = home, slot
        loc = np.where(bk >= 0, (bk - home[A.rows]) * b + np.asarray(A.cols) % b, 2 * b + np.asarray(A.cols) - K * b)
        w_ = 2 * b + G
        self._a_dst = (home[A.rows] * self.rmax + slot[A.rows]) * w_ + loc
        self._w_dst = home * self.rmax + slot

    # --- operators: P as its blocks, A as dense rows per home block -------------------------
    def ops(self, p_data, a_data):
        K, b, G = self.K, self.b, self.G
        oD, oL, oB, oG = self._offs
        buf = jnp.zeros(self._buf, p_data.dtype).at[self._p_dst].add(p_data[self._p_src])
        P = (buf[oD:oL].reshape(K, b, b), buf[oL:oB].reshape(K, b, b), buf[oB:oG].reshape(K, b, G),
             buf[oG:].reshape(G, G))
        wl = 2 * b + G
        R = jnp.zeros(K * self.rmax * wl, a_data.dtype).at[self._a_dst].add(a_data).reshape(K, self.rmax, wl)
        return P, R

    def _local(self, x):
        """(K, 2b + G): for each block k the variables [x_k, x_{k+1}, x_g] its rows may touch."""
        K, b = self.K, self.b
        xb = x[: K * b].reshape(K, b)
        nxt = jnp.concatenate([xb[1:], jnp.zeros((1, b), x.dtype)])
        return jnp.concatenate([xb, nxt, jnp.broadcast_to(x[K * b:], (K, self.G))], axis=1)

    def _unlocal(self, X):
        b = self.b
        xb = X[:, :b] + jnp.concatenate([jnp.zeros((1, b), X.dtype), X[:-1, b:2 * b]])
        return jnp.concatenate([xb.reshape(-1), jnp.sum(X[:, 2 * b:], axis=0)])

    def pmv(self, ops, x):
        (D, L, B, Gg), _ = ops
        K, b = self.K, self.b
        xb, xg = x[: K * b].reshape(K, b), x[K * b:]
        yb = jnp.einsum("kij,kj->ki", D, xb) + jnp.einsum("kig,g->ki", B, xg)
        low = jnp.einsum("kij,kj->ki", L, xb)                      # block (k+1, k) times x_k
        up = jnp.einsum("kji,kj->ki", L, jnp.concatenate([xb[1:], jnp.zeros((1, b), x.dtype)]))
        yb = yb + up + jnp.concatenate([jnp.zeros((1, b), x.dtype), low[:-1]])
        yg = jnp.einsum("kig,ki->g", B, xb) + Gg @ xg
        return jnp.concatenate([yb.reshape(-1), yg])

    def amv(self, ops, x):
        Y = jnp.einsum("krw,kw->kr", ops[1], self._local(x)).reshape(-1)
        return Y[self._w_dst]

    def armv(self, ops, y):
        Yl = jnp.zeros(self.K * self.rmax, y.dtype).at[self._w_dst].set(y).reshape(self.K, self.rmax)
        return self._unlocal(jnp.einsum("krw,kr->kw", ops[1], Yl))

    def scale(self, ops, d, e, c):
        """The operators of c·DPD and EAD (Ruiz equilibration) for diagonal d (n,) and e (m,)."""
        (D, L, B, Gg), R = ops
        K, b = self.K, self.b
        db, dg = d[: K * b].reshape(K, b), d[K * b:]
        dn = jnp.concatenate([db[1:], jnp.zeros((1, b), d.dtype)])
        P = (c * D * db[:, :, None] * db[:, None, :], c * L * dn[:, :, None] * db[:, None, :],
             c * B * db[:, :, None] * dg[None, None, :], c * Gg * dg[:, None] * dg[None, :])
        El = jnp.zeros(K * self.rmax, d.dtype).at[self._w_dst].set(e).reshape(K, self.rmax)
        return P, R * El[:, :, None] * self._local(d)[:, None, :]

    def absmax(self, ops):
        """(‖column j of [P; A]‖∞ (n,), ‖row i of A‖∞ (m,))."""
        (D, L, B, Gg), R = ops
        b = self.b
        z = jnp.zeros((1, b), D.dtype)
        pb = jnp.maximum(jnp.maximum(jnp.max(jnp.abs(D), axis=1), jnp.max(jnp.abs(B), axis=2)),
                         jnp.maximum(jnp.max(jnp.abs(L), axis=1),
                                     jnp.concatenate([z, jnp.max(jnp.abs(L[:-1]), axis=2)])))
        pg = jnp.maximum(jnp.max(jnp.abs(B), axis=(0, 1)), jnp.max(jnp.abs(Gg), axis=0))
        Ra = jnp.abs(R)
        ac = jnp.max(Ra, axis=1)
        ab = jnp.maximum(ac[:, :b], jnp.concatenate([z, ac[:-1, b:2 * b]]))
        cols = jnp.maximum(jnp.concatenate([pb.reshape(-1), pg]), jnp.concatenate([ab.reshape(-1), jnp.max(ac[:, 2 * b:], axis=0)]))
        rows = jnp.max(Ra, axis=2).reshape(-1)[self._w_dst]
        return cols, rows

    def _blocks(self, ops, w, diag):
        (D, L, B, Gg), R = ops
        K, b = self.K, self.b
        d = jnp.broadcast_to(diag, (K * b + self.G,))
        D = D + jax.vmap(jnp.diag)(d[: K * b].reshape(K, b))
        Gg = Gg + jnp.diag(d[K * b:])
        W = jnp.zeros(K * self.rmax, R.dtype).at[self._w_dst].set(w).reshape(K, self.rmax)
        C = jnp.einsum("kri,krj->kij", R * W[:, :, None], R)
        D = D + C[:, :b, :b]
        D = D.at[1:].add(C[:-1, b:2 * b, b:2 * b])
        L = L + C[:, b:2 * b, :b]
        B = B + C[:, :b, 2 * b:]
        B = B.at[1:].add(C[:-1, b:2 * b, 2 * b:])
        Gg = Gg + jnp.sum(C[:, 2 * b:, 2 * b:], axis=0)
        return D, L, B, Gg

    def factor(self, ops, w, diag):
        """(factor, ok): ok is False when M is not positive definite.

        The factor keeps C_k⁻¹ rather than C_k: the scans of `solve` are then matrix products
        only (a triangular solve inside a scan is ~10× slower on CPU)."""
        D, L, B, Gg = self._blocks(ops, w, diag)
        b, G = self.b, self.G
        eye = jnp.eye(b, dtype=D.dtype)

        def body(carry, blk):
            E_prev, F_prev, S = carry
            Dk, Lk, Bk = blk
            Ci = _tri(jnp.linalg.cholesky(Dk - E_prev @ E_prev.T), eye)     # C_k⁻¹
            Ek = Lk @ Ci.T                                                    # L_k C_k⁻ᵀ
            Fk = (Bk.T - F_prev @ E_prev.T) @ Ci.T
            return (Ek, Fk, S + Fk @ Fk.T), (Ci, Ek, Fk)

        z = jnp.zeros((b, b), D.dtype)
        (_, _, S), (Ci, E, F) = jax.lax.scan(body, (z, jnp.zeros((G, b), D.dtype), jnp.zeros((G, G), D.dtype)),
                                             (D, L, B), unroll=self.unroll)
        Cg = jnp.linalg.cholesky(Gg - S)
        fac = (Ci, E, F, Cg)
        ok = jnp.all(jnp.isfinite(Ci)) & jnp.all(jnp.isfinite(Cg))
        return fac, ok

    def solve(self, fac, rhs):
        Ci, E, F, Cg = fac
        K, b = self.K, self.b
        r = rhs[: K * b].reshape(K, b)
        rg = rhs[K * b:]

        def fwd(u_prev, blk):
            Cik, Ek_prev, rk = blk
            uk = Cik @ (rk - Ek_prev @ u_prev)
            return uk, uk

        E_prev = jnp.concatenate([jnp.zeros_like(E[:1]), E[:-1]])
        _, u = jax.lax.scan(fwd, jnp.zeros(b, rhs.dtype), (Ci, E_prev, r), unroll=self.unroll)
        ug = _tri(Cg, rg - jnp.einsum("kgb,kb->g", F, u))
        xg = _tri(Cg, ug, trans=True)

        def bwd(x_next, blk):
            Cik, Ek, Fk, uk = blk
            xk = Cik.T @ (uk - Ek.T @ x_next - Fk.T @ xg)
            return xk, xk

        _, x = jax.lax.scan(bwd, jnp.zeros(b, rhs.dtype), (Ci, E, F, u), reverse=True, unroll=self.unroll)
        return jnp.concatenate([x.reshape(-1), xg])
