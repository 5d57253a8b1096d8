"""Refine an approximate QP solution to the exact one on its active set (a primal-dual active-set polish).

ADMM's solutions are too inaccurate for the SQP's fast local convergence and for a KKT test.
Given OSQP's guess, solve the equality-constrained QP on the guessed active set W with the
*exact* Lagrangian Hessian,

    [H + δI   A_Wᵀ] [d]   [−g ]
    [A_W      −εI ] [y] = [ b_W],

with δ from inertia control, then check the rows outside W and the multipliers' signs; add
violated rows, drop wrong-signed ones, and repeat a few times.  None when it does not settle.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from solvers.convexify import Ladder

# −ε on the working set's rows (dependent rows stay factorisable; iterative refinement then
# solves the unregularised system).  Not smaller: at 1e-10 the −ε of a dependent row was absorbed
# by terms a²/δ of 1e6 and more and cancelled exactly, a zero pivot that cost a factorisation at a
# larger δ (halt: 13 breakdowns in 6 solves, 5 at 1e-8, the same iterates and optima)
EPS_REG = 1e-8


class ActiveSetPolish:
    def __init__(self, h_rows, h_cols, a_layout, n, m, n_eq, rounds=40, tol=1e-9):
        self.h_rows, self.h_cols = np.asarray(h_rows), np.asarray(h_cols)
        self.a = a_layout
        order = np.argsort(a_layout.perm)            # COO position → CSC position
        self._a_rows = a_layout.indices[order]
        self._a_cols = np.repeat(np.arange(n), np.diff(a_layout.indptr))[order]
        self.n, self.m, self.n_eq = n, m, n_eq
        self.rounds, self.tol = rounds, tol
        self.ladder = Ladder()
        self.refine = 2
        self.consistency = 1e-3   # a working set whose rows the KKT solve cannot meet: dependent, inconsistent
        self._kkt_pattern()

    def reset(self):
        self.ladder.reset()

    def guess(self, a_data, l, u, x, y):
        """Working set (upper, lower masks) guessed from an approximate primal-dual QP solution:
        the rows met to 1e-6 (relative) whose multiplier has the right sign."""
        ax = self.a.view(a_data) @ x
        fin_u, fin_l = np.isfinite(u), np.isfinite(l)
        scale = 1.0 + np.abs(np.where(fin_u, u, 0)) + np.abs(np.where(fin_l, l, 0))
        upper = fin_u & (u - ax <= 1e-6 * scale) & (y > -1e-6)
        lower = fin_l & (ax - l <= 1e-6 * scale) & (y < 1e-6) & ~upper
        return upper, lower

    def __call__(self, h_data, g, a_data, l, u, working, floor=0.0, shift=None, max_rounds=None):
        """(d, y, working set) of the QP on the Hessian h_data, or None when it does not settle.

        shift=None: inertia control (the exact Hessian; δ ≥ floor from the ladder); a number: h_data
        is convex already and gets that δ, without a search (the convexified QP solved exactly).
        max_rounds: at most this many working sets (default self.rounds)."""
        m = self.m
        A = self.a.view(a_data)
        fin_u, fin_l = np.isfinite(u), np.isfinite(l)
        scale = 1.0 + np.abs(np.where(fin_u, u, 0)) + np.abs(np.where(fin_l, l, 0))
        eq = np.zeros(m, bool)
        eq[: self.n_eq] = True
        eq |= fin_l & fin_u & (u - l <= 1e-12 * scale)
        upper, lower = (w.copy() for w in working)
        upper &= ~eq & fin_u
        lower &= ~eq & fin_l & ~upper
        h_data = np.asarray(h_data, float)
        a_data = np.asarray(a_data, float)
        block, worst = True, np.inf
        known = shift                         # a δ known to give this round's KKT matrix the right inertia
        for rounds in range(self.rounds if max_rounds is None else max_rounds):
            w = np.flatnonzero(eq | upper | lower)
            sol = self._solve(h_data, a_data, w, g, np.where(eq | upper, u, l)[w], floor, rounds == 0, known)
            if sol is None:
                return None
            d, yw, delta = sol
            y = np.zeros(m)
            y[w] = yw
            r = A @ d
            target = np.where(eq | upper, u, l)
            if np.max(np.abs(r[w] - target[w]) / scale[w], initial=0.0) > self.consistency:
                return None        # inconsistent working set (dependent rows, an infeasible QP)
            if m == 0:                          # nothing but the objective: the Newton step
                return d, y, (upper, lower)
            over = np.where(fin_u & ~eq & ~upper, (r - u) / scale, 0.0)
            under = np.where(fin_l & ~eq & ~lower, (l - r) / scale, 0.0)
            wrong = np.where(upper, -y, 0.0) + np.where(lower, y, 0.0)
            k_over, k_under = int(np.argmax(over)), int(np.argmax(under))
            if max(over[k_over], under[k_under]) > 1e-9:
                # add the most violated row; one at a time, since adding every violated row at
                # once made dependent, inconsistent working sets on halt_push
                if over[k_over] >= under[k_under]:
                    upper[k_over] = True
                else:
                    lower[k_under] = True
                known = delta
                continue
            drop = wrong > 1e-9 * max(1.0, np.max(np.abs(y)))
            if not drop.any():
                return d, y, (upper, lower)
            # drop every wrong-signed row at once while that leaves fewer of them than before,
            # else the most wrong-signed one (the textbook rule, which cannot cycle as easily)
            block = block and drop.sum() < worst
            worst = min(worst, drop.sum())
            if not block:
                drop = np.arange(m) == int(np.argmax(wrong))
            upper &= ~drop
            lower &= ~drop
            known = shift
        return None

    def _kkt_pattern(self):
        """The upper triangle of the KKT matrix over *all* m rows, as a fixed CSC pattern: H, Aᵀ and
        the diagonal.  A row outside the working set has its A entries zeroed and −1 on the
        diagonal (its multiplier is then 0), so every working set factorises on one pattern."""
        n, m = self.n, self.m
        diag = np.arange(n + m)
        rows = np.concatenate([self.h_rows, self._a_cols, diag])
        cols = np.concatenate([self.h_cols, n + self._a_rows, diag])
        key = cols * (n + m) + rows
        uniq, self._slot = np.unique(key, return_inverse=True)
        self._indices = (uniq % (n + m)).astype(np.int32)
        self._indptr = np.searchsorted(uniq // (n + m), np.arange(n + m + 1)).astype(np.int32)
        zero = np.zeros(len(self._indices))
        self._upper = sp.csc_matrix((zero, self._indices, self._indptr), shape=(n + m, n + m))
        col = np.repeat(np.arange(n + m), np.diff(self._indptr))
        # the whole symmetric matrix as CSR on its own fixed pattern, filled from the upper triangle's
        # data by one gather: one matrix-vector product per refinement step instead of two
        off = self._indices != col
        r_full = np.concatenate([self._indices, col[off]])
        c_full = np.concatenate([col, self._indices[off]])
        src = np.concatenate([np.arange(len(col)), np.flatnonzero(off)])
        order = np.lexsort((c_full, r_full))
        self._full_src = src[order]
        self._full = sp.csr_matrix((zero[self._full_src], c_full[order], np.searchsorted(r_full[order], np.arange(n + m + 1))),
                                   shape=(n + m, n + m))

    def _solve(self, h_data, a_data, w, g, b, floor=0.0, shrink=True, shift=None):
        """(d, y_W) of the KKT system on the working set w (its rows of b), on the fixed pattern; δ from
        the ladder (≥ floor), or `shift` itself where the inertia is known to be right; and that δ."""
        n, m = self.n, self.m
        inw = np.zeros(m, bool)
        inw[w] = True
        row_diag = np.where(inw, -EPS_REG, -1.0)
        fixed = np.concatenate([h_data, np.where(inw[self._a_rows], a_data, 0.0)])
        size = n + m

        def build(delta):
            vals = np.concatenate([fixed, np.full(n, delta), row_diag])
            self._upper.data = np.bincount(self._slot, weights=vals, minlength=len(self._indices))
            return self._upper

        if shift is not None:
            # the inertia is known: a positive definite H (shift given), or one row more in the working
            # set than in a KKT matrix of the right inertia (the null space shrinks; a dependent row
            # gets its −ε), so a factorisation is enough
            upper = build(shift)
            fac = self.ladder.factor.factorise(upper)
            if fac is None:
                return None
        else:
            try:
                shift, fac, upper = self.ladder.search(build, n, floor, shrink)
            except FloatingPointError:
                return None
        # the unregularised KKT operator (rows outside w keep their −1): the matrix + εI_w
        self._full.data = upper.data[self._full_src]
        eps_w = np.concatenate([np.zeros(n), np.where(inw, EPS_REG, 0.0)])

        def kkt(v):
            return self._full @ v + eps_w * v

        rhs = np.zeros(size)
        rhs[:n] = -g
        rhs[n + np.asarray(w)] = b
        sol = fac.solve(rhs)
        tol = 1e-13 * (1.0 + np.max(np.abs(rhs)))
        for _ in range(self.refine):          # iterative refinement against the unregularised KKT system
            res = rhs - kkt(sol)
            if not np.max(np.abs(res)) > tol:
                break
            sol = sol + fac.solve(res)
        if not np.all(np.isfinite(sol)):
            return None
        return sol[:n], sol[n:][w], shift
