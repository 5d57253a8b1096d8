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

from .convexify import Ladder

EPS_REG = 1e-10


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

    def guess(self, a_data, l, u, x, y):
        """Working set (upper, lower masks) guessed from an approximate primal-dual QP solution."""
        ax = self.a.matrix(a_data) @ x
        fin_u, fin_l = np.isfinite(u), np.isfinite(l)
        scale = 1.0 + np.abs(np.where(fin_u, u, 0)) + np.abs(np.where(fin_l, l, 0))
        upper = fin_u & (u - ax <= 1e-6 * scale) & (y > -1e-6)
        lower = fin_l & (ax - l <= 1e-6 * scale) & (y < 1e-6) & ~upper
        return upper, lower

    def __call__(self, h_data, g, a_data, l, u, working, floor=0.0):
        """(d, y, working set) of the QP on the exact Hessian, or None when it does not settle."""
        n, m = self.n, self.m
        A = self.a.matrix(a_data).tocsr()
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
        for _ in range(self.rounds):
            w = np.flatnonzero(eq | upper | lower)
            sol = self._solve(h_data, a_data, w, g, np.where(eq | upper, u, l)[w], floor)
            if sol is None:
                return None
            d, yw = sol
            y = np.zeros(m)
            y[w] = yw
            r = A @ d
            target = np.where(eq | upper, u, l)
            if np.max(np.abs(r[w] - target[w]) / scale[w], initial=0.0) > self.consistency:
                return None        # inconsistent working set (dependent rows, an infeasible QP)
            over = np.where(fin_u & ~eq & ~upper, (r - u) / scale, 0.0)
            under = np.where(fin_l & ~eq & ~lower, (l - r) / scale, 0.0)
            if m == 0:                          # nothing but the objective: the Newton step
                return d, y, (upper, lower)
            k_over, k_under = int(np.argmax(over)), int(np.argmax(under))
            if max(over[k_over], under[k_under]) > 1e-9:
                if over[k_over] >= under[k_under]:
                    upper[k_over] = True
                else:
                    lower[k_under] = True
                continue
            wrong = np.where(upper, -y, 0.0) + np.where(lower, y, 0.0)
            k = int(np.argmax(wrong))
            if wrong[k] <= 1e-9 * max(1.0, np.max(np.abs(y))):
                return d, y, (upper, lower)
            upper[k] = lower[k] = False
        return None

    def _solve(self, h_data, a_data, w, g, b, floor=0.0):
        """(d, y_W) of the KKT system on the working set w, its upper triangle assembled as one COO."""
        n, k = self.n, len(w)
        pos = np.full(self.m, -1)
        pos[w] = np.arange(k)
        sel = pos[self._a_rows] >= 0
        diag = np.arange(n + k)
        rows = np.concatenate([self.h_rows, self._a_cols[sel], diag])
        cols = np.concatenate([self.h_cols, n + pos[self._a_rows[sel]], diag])
        fixed = np.concatenate([h_data, a_data[sel]])
        reg = np.concatenate([np.zeros(n), np.full(k, -EPS_REG)])

        def build(delta):
            shift = np.concatenate([np.full(n, delta), reg[n:]])
            return sp.csc_matrix((np.concatenate([fixed, shift]), (rows, cols)), shape=(n + k, n + k))

        try:
            delta, fac = self.ladder.search(build, n, floor)
        except FloatingPointError:
            return None
        upper = build(delta)
        off = sp.triu(upper, 1)
        d_un = upper.diagonal() - np.concatenate([np.zeros(n), reg[n:]])   # the unregularised diagonal

        def kkt(v):
            return off @ v + off.T @ v + d_un * v

        rhs = np.concatenate([-g, b])
        sol = fac.solve(rhs)
        for _ in range(self.refine):          # iterative refinement against the unregularised KKT system
            sol = sol + fac.solve(rhs - kkt(sol))
        if not np.all(np.isfinite(sol)):
            return None
        return sol[:n], sol[n:]
