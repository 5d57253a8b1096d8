"""Inertia control: the smallest shift δ (on a geometric ladder) that gives a symmetric matrix the wanted inertia.

Used twice by the SQP: H + δI ≻ 0 for the convex QP that OSQP solves, and the KKT matrix of
the exact Hessian on the active set with inertia (n, m), which holds when H + δI is positive
definite on the null space of the active constraints (as IPOPT's inertia correction).  The
inertia comes from a sparse LDLᵀ (qdldl).  A `Factor` keeps qdldl's ordering and symbolic
analysis for a fixed pattern, so a new matrix of that pattern costs a numeric factorisation only.
"""
from __future__ import annotations

import numpy as np
import qdldl

from solvers import ldl

DELTA_MIN, DELTA_FIRST, DELTA_MAX = 1e-8, 1e-4, 1e10


class Factor:
    """LDLᵀ of symmetric matrices of one fixed sparsity pattern (given by their upper triangle): by
    QDLDL's C routines on a fixed ordering (`ldl.Pattern`), or by `qdldl.Solver` where those are
    unavailable or the pattern is not the one seen first."""

    def __init__(self):
        self._solver = None
        self._pattern = None                 # the ldl.Pattern of the first pattern seen; False: unavailable

    def _ldl(self, upper_csc):
        if self._pattern is None:
            self._pattern = ldl.Pattern.load(upper_csc) or False
        return self._pattern if self._pattern and self._pattern.matches(upper_csc) else None

    def factorise(self, upper_csc):
        """A factorisation of this matrix (an object with ``solve(b)``); None on breakdown."""
        pattern = self._ldl(upper_csc)
        if pattern is not None:
            return pattern if pattern.factorise(upper_csc) >= 0 else None
        return self._qdldl(upper_csc)

    def _qdldl(self, upper_csc):
        try:
            if self._solver is None:
                self._solver = qdldl.Solver(upper_csc, upper=True)
            else:
                self._solver.update(upper_csc, upper=True)
        except Exception:
            self._solver = None              # start afresh: a failed update leaves no usable factor
        return self._solver

    def positive_pivots(self, upper_csc):
        """(number of positive pivots, the factorisation) of this matrix; (−1, None) on breakdown."""
        pattern = self._ldl(upper_csc)
        if pattern is not None:
            pos = pattern.factorise(upper_csc)
            return (pos, pattern) if pos >= 0 else (-1, None)
        solver = self._qdldl(upper_csc)
        if solver is None:
            return -1, None
        dvec = solver.factors()[1]
        if not np.all(np.isfinite(dvec)) or np.any(dvec == 0):
            return -1, None
        return int(np.sum(dvec > 0)), solver


class Ladder:
    """Remembers the last δ; tries δ_last/3 first, then grows it ×8 (×100 from nothing)."""

    def __init__(self):
        self.last = 0.0
        self.factor = Factor()

    def reset(self):
        """Forget the last δ (a new solve starts as from scratch); the factor's pattern stays."""
        self.last = 0.0

    def search(self, build, wanted, floor=0.0, shrink=True, cap=DELTA_MAX):
        """build(δ) → upper CSC (one pattern for every δ and call); returns (δ, qdldl solver, that
        matrix) with `wanted` positive pivots and floor ≤ δ ≤ cap.  shrink=False starts at the last δ itself (for a
        matrix that differs little from the last one, where δ_last/3 mostly fails)."""
        delta = max(floor, 0.0 if self.last == 0.0 else self.last / (3.0 if shrink else 1.0))
        while delta <= cap:
            matrix = build(max(delta, DELTA_MIN))
            pos, fac = self.factor.positive_pivots(matrix)
            if pos == wanted:
                if floor == 0.0:
                    self.last = delta
                return max(delta, DELTA_MIN), fac, matrix
            delta = DELTA_FIRST if delta == 0.0 else delta * (8.0 if self.last > 0 else 100.0)
        raise FloatingPointError("no shift gives the wanted inertia (non-finite values?)")
