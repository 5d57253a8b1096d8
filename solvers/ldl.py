"""LDLᵀ of sparse symmetric matrices of one fixed pattern by QDLDL's own C routines.

The `qdldl` module's Solver does the numeric factorisation in C, but its only way to read the
pivots (`factors()`) copies L into a new SciPy matrix every call: about as long as the
factorisation itself, for inertia control that only needs the signs of D.  QDLDL's C interface
(`QDLDL_etree`, `QDLDL_factor`, `QDLDL_solve`, exported by the same extension module) returns the
number of positive pivots directly.  So the ordering (AMD) comes from `qdldl.Solver` once per
pattern, and each factorisation of a new matrix on that pattern is one gather and one C call.

`Pattern.load` returns None where the extension does not export those routines or they fail a
self-test (then `convexify.Factor` keeps to `qdldl.Solver`).
"""
from __future__ import annotations

import ctypes

import numpy as np
import qdldl
import scipy.sparse as sp

_INT = np.int64                       # QDLDL_int of the qdldl wheels (built with QDLDL_LONG)
_LIB = None


def _routines():
    """The C routines (etree, factor, solve) with their argument types; None where unavailable."""
    global _LIB
    if _LIB is None:
        try:
            lib = ctypes.CDLL(qdldl.__file__)
            p, i = ctypes.c_void_p, ctypes.c_int64
            lib.QDLDL_etree.argtypes, lib.QDLDL_etree.restype = [i, p, p, p, p, p], i
            lib.QDLDL_factor.argtypes, lib.QDLDL_factor.restype = [i] + [p] * 13, i
            lib.QDLDL_solve.argtypes, lib.QDLDL_solve.restype = [i, p, p, p, p, p], None
            _LIB = lib if _self_test(lib) else False
        except (OSError, AttributeError):
            _LIB = False
    return _LIB or None


def _ptr(a):
    return a.ctypes.data


class Pattern:
    """LDLᵀ factorisations of matrices given by their upper triangle on one CSC pattern."""

    def __init__(self, lib, upper_csc, order):
        n = upper_csc.shape[0]
        self.lib, self.n, self.order = lib, n, np.asarray(order, _INT)
        self._indices, self._indptr = upper_csc.indices, upper_csc.indptr
        col = np.repeat(np.arange(n), np.diff(upper_csc.indptr))
        inv = np.empty(n, _INT)
        inv[self.order] = np.arange(n)
        r, c = inv[upper_csc.indices], inv[col]
        r, c = np.minimum(r, c), np.maximum(r, c)            # the upper triangle of P A Pᵀ
        self._gather = np.lexsort((r, c))                    # its CSC order, from A's data order
        self.Ap = np.searchsorted(c[self._gather], np.arange(n + 1)).astype(_INT)
        self.Ai = np.ascontiguousarray(r[self._gather], _INT)
        self.nnz = len(upper_csc.indices)
        self.Lnz, self.etree = np.zeros(n, _INT), np.zeros(n, _INT)
        work = np.zeros(n, _INT)             # referenced until the call returns
        total = lib.QDLDL_etree(n, _ptr(self.Ap), _ptr(self.Ai), _ptr(work), _ptr(self.Lnz), _ptr(self.etree))
        if total < 0:
            raise ValueError("the pattern is not an upper triangle with a full diagonal")
        self.Lp = np.concatenate([[0], np.cumsum(self.Lnz)]).astype(_INT)
        self.Li, self.Lx = np.zeros(max(total, 1), _INT), np.zeros(max(total, 1))
        self.D, self.Dinv = np.zeros(n), np.zeros(n)
        self._bwork, self._iwork, self._fwork = np.zeros(n, np.uint8), np.zeros(3 * n, _INT), np.zeros(n)
        self._Ax = np.zeros(self.nnz)
        self._args = [_ptr(a) for a in (self.Ap, self.Ai, self._Ax, self.Lp, self.Li, self.Lx, self.D, self.Dinv,
                                        self.Lnz, self.etree, self._bwork, self._iwork, self._fwork)]
        self._solve_args = [_ptr(a) for a in (self.Lp, self.Li, self.Lx, self.Dinv)]

    @classmethod
    def load(cls, upper_csc):
        """A Pattern for upper_csc's pattern (AMD order from qdldl.Solver); None where unavailable."""
        lib = _routines()
        if lib is None:
            return None
        try:
            probe = sp.csc_matrix((np.ones(upper_csc.nnz), upper_csc.indices, upper_csc.indptr), shape=upper_csc.shape)
            probe = probe + sp.eye(upper_csc.shape[0], format="csc") * upper_csc.shape[0]   # diagonally dominant
            order = qdldl.Solver(probe, upper=True).factors()[2]
        except Exception:
            return None
        return cls(lib, upper_csc, order)

    def matches(self, upper_csc):
        """Whether upper_csc has this pattern (the same index arrays, or equal ones)."""
        same = lambda a, b: a is b or np.array_equal(a, b)    # noqa: E731
        return same(upper_csc.indices, self._indices) and same(upper_csc.indptr, self._indptr)

    def factorise(self, upper_csc):
        """Factorise a matrix of this pattern; its number of positive pivots, −1 on breakdown (a zero
        or non-finite pivot)."""
        self._Ax[:] = upper_csc.data[self._gather]
        pos = self.lib.QDLDL_factor(self.n, *self._args)
        if pos < 0 or not np.isfinite(self.D).all():
            return -1
        return int(pos)

    def solve(self, b):
        """A⁻¹ b with the last factorisation."""
        x = np.ascontiguousarray(np.asarray(b, float)[self.order])
        self.lib.QDLDL_solve(self.n, *self._solve_args, _ptr(x))
        out = np.empty_like(x)
        out[self.order] = x
        return out


def _self_test(lib):
    """Whether the routines factorise and solve a small indefinite system correctly."""
    K = np.array([[4.0, 1.0, 0.0, 1.0], [1.0, 3.0, 1.0, 0.0], [0.0, 1.0, -2.0, 0.5], [1.0, 0.0, 0.5, -1.0]])
    upper = sp.csc_matrix(np.triu(K))
    pat = Pattern(lib, upper, np.arange(4))
    if pat.factorise(upper) != 2:
        return False
    b = np.arange(1.0, 5.0)
    return bool(np.allclose(pat.solve(b), np.linalg.solve(K, b), rtol=1e-12, atol=1e-12))
