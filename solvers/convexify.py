"""Inertia control: the smallest shift δ (on a geometric ladder) that gives a symmetric matrix the wanted inertia.

Used twice by the SQP: H + δI ≻ 0 for the convex QP that OSQP solves, and the KKT matrix of
the exact Hessian on the active set with inertia (n, m), which holds when H + δI is positive
definite on the null space of the active constraints (as IPOPT's inertia correction).  The
inertia comes from a sparse LDLᵀ (qdldl).
"""
from __future__ import annotations

import numpy as np
import qdldl

DELTA_MIN, DELTA_FIRST, DELTA_MAX = 1e-8, 1e-4, 1e10


def positive_pivots(upper_csc):
    """(number of positive pivots, factor) of a symmetric matrix given by its upper triangle; (−1, None) on breakdown."""
    try:
        f = qdldl.Solver(upper_csc, upper=True)
        dvec = f.factors()[1]
    except Exception:
        return -1, None
    if not np.all(np.isfinite(dvec)) or np.any(dvec == 0):
        return -1, None
    return int(np.sum(dvec > 0)), f


class Ladder:
    """Remembers the last δ; tries δ_last/3 first, then grows it ×8 (×100 from nothing)."""

    def __init__(self):
        self.last = 0.0

    def search(self, build, wanted, floor=0.0):
        """build(δ) → upper CSC; returns (δ, factor) with `wanted` positive pivots and δ ≥ floor."""
        delta = max(floor, 0.0 if self.last == 0.0 else self.last / 3.0)
        while delta <= DELTA_MAX:
            pos, fac = positive_pivots(build(max(delta, DELTA_MIN)))
            if pos == wanted:
                if floor == 0.0:
                    self.last = delta
                return max(delta, DELTA_MIN), fac
            delta = DELTA_FIRST if delta == 0.0 else delta * (8.0 if self.last > 0 else 100.0)
        raise FloatingPointError("no shift gives the wanted inertia (non-finite values?)")
