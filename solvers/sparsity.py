"""Derivative sparsity patterns read off a function's jaxpr (dependency propagation), with nothing compiled.

`patterns(fn, n, z, *args)` traces fn(z, *args) → (outputs...) to a jaxpr and propagates, for every
intermediate array, which of the n entries of z each of its elements depends on (a boolean array
of its shape + (n,)); the Jacobian pattern of an output is its dependency array.  The Hessian
pattern of any weighted sum of the outputs (the Lagrangian) is collected globally: every live
nonlinear operation adds the pairs of variables it couples (a·b: deps(a) × deps(b); a unary
nonlinearity: deps × deps), as sparsity tracers do (Gowda et al.; SparseConnectivityTracer.jl).

The patterns are structural: they hold for every value of `args` (task parameters are generic
nonzeros), unlike derivatives sampled at random points.  Constants of the jaxpr (literals,
closed-over arrays, what only they compute) keep their values: a product with a constant's zero,
a `select_n` on a constant predicate and a gather at constant indices are exact.  A primitive
without a rule here (loops, scatters, callbacks) or indices that depend on args or z raise
`Unsupported`; the caller then detects numerically.
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import numpy as np
import scipy.sparse as sp
from jax.extend import core as jcore

from solvers.jaxpr_numpy import Unsupported, evaluate, move

CONST, PARAM, VAR = 0, 1, 2          # what a value depends on: nothing, args only, z

ZERO_DERIVATIVE = {"sign", "floor", "ceil", "round", "is_finite", "lt", "le", "gt", "ge", "eq", "ne", "and", "or",
                   "not", "xor", "iota", "argmax", "argmin", "nextafter", "shift_left", "shift_right_logical",
                   "shift_right_arithmetic", "population_count", "clz", "stop_gradient"}
PIECEWISE_LINEAR = {"add", "sub", "neg", "add_any", "copy", "copy_p", "max", "min", "abs", "clamp", "rem",
                    "reduce_precision", "real", "imag", "conj", "optimization_barrier", "sharding_constraint"}
NONLINEAR = {"sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "exp",
             "exp2", "log", "log1p", "expm1", "sqrt", "rsqrt", "cbrt", "logistic", "erf", "erfc", "erf_inv", "lgamma",
             "digamma", "square", "pow", "atan2"}
CALLS = {"jit": "jaxpr", "pjit": "jaxpr", "closed_call": "call_jaxpr", "core_call": "call_jaxpr",
         "remat": "jaxpr", "checkpoint": "jaxpr", "custom_jvp_call": "call_jaxpr", "custom_vjp_call": "call_jaxpr",
         "custom_vjp_call_jaxpr": "fun_jaxpr"}
class Dep(NamedTuple):
    """One value: its dependencies on z, g (shape + (n,), bool; None: none), its kind (CONST, PARAM, VAR),
    unless it depends on z a memoised thunk of its value, and its shape; zero (shape, bool; None: none): the
    elements known to be 0 whatever z (a product with a zero), whose dependencies are dropped."""
    g: np.ndarray | None
    kind: int
    value: object = None
    shape: tuple = ()
    zero: np.ndarray | None = None


def _memo(fn):
    box = []
    return lambda: box[0] if box else (box.append(fn()) or box[0])


class _Tracer:
    def __init__(self, n):
        self.n, self.pairs = n, []

    # -- helpers ---------------------------------------------------------------------------------------
    def zeros(self, shape):
        return np.zeros(tuple(shape) + (self.n,), bool)

    def full(self, d: Dep, shape=None):
        shape = d.shape if shape is None else shape
        return self.zeros(shape) if d.g is None else np.broadcast_to(d.g, tuple(shape) + (self.n,))

    def couple(self, a, b):
        """Record the Hessian pairs deps(a[e]) × deps(b[e]) of each element e (arrays of one shape + (n,))."""
        if a is None or b is None:
            return
        A = sp.csr_matrix(a.reshape(-1, self.n).astype(np.float32))
        B = sp.csr_matrix(b.reshape(-1, self.n).astype(np.float32))
        if A.nnz and B.nnz:
            self.pairs.append((A.T @ B).tocoo())

    def hessian(self) -> np.ndarray:
        h = np.zeros((self.n, self.n), bool)
        for p in self.pairs:
            h[p.row, p.col] = True
        return h | h.T

    # -- one jaxpr --------------------------------------------------------------------------------------
    def run(self, jaxpr, consts, deps, live_out):
        env = {}

        def read(v):
            if isinstance(v, jcore.Literal):
                val = np.asarray(v.val)
                return Dep(None, CONST, lambda: val, val.shape)
            return env[v]

        for v, c in zip(jaxpr.constvars, consts):
            val = np.asarray(c)
            env[v] = Dep(None, CONST, lambda val=val: val, val.shape)
        for v, d in zip(jaxpr.invars, deps):
            env[v] = d
        pending, kept = [], self.pairs
        for eqn in jaxpr.eqns:                       # the Hessian pairs of each equation, kept if it is live
            self.pairs = []
            outs = self.eqn(eqn, [read(v) for v in eqn.invars], True)
            pending.append(self.pairs)
            for v, d in zip(eqn.outvars, outs):
                env[v] = d
        self.pairs = kept
        for i in self._live(jaxpr, live_out, env):
            self.pairs.extend(pending[i])
        return [read(v) for v in jaxpr.outvars]

    @staticmethod
    def _live(jaxpr, live_out, env):
        """Indices of the equations whose outputs reach a live output through a differentiable operand; an
        equation whose outputs are all known zeros (a product with a zero) passes nothing on."""
        live_vars = {v for v, lv in zip(jaxpr.outvars, live_out) if lv and not isinstance(v, jcore.Literal)}
        live = set()
        for i in range(len(jaxpr.eqns) - 1, -1, -1):
            eqn = jaxpr.eqns[i]
            if not any(v in live_vars for v in eqn.outvars):
                continue
            if all(env[v].zero is not None and env[v].zero.all() for v in eqn.outvars):
                continue
            live.add(i)
            for j, v in enumerate(eqn.invars):
                if not isinstance(v, jcore.Literal) and _differentiable(eqn.primitive.name, j):
                    live_vars.add(v)
        return live

    def eqn(self, eqn, ins, live):
        name, prm = eqn.primitive.name, eqn.params
        shapes = [tuple(v.aval.shape) for v in eqn.outvars]
        kind = max((d.kind for d in ins), default=CONST)
        if kind < VAR:                     # no z inside: a value (a thunk), no dependencies
            thunk = _memo(lambda: evaluate(eqn, [d.value() for d in ins]))
            return [Dep(None, kind, (lambda j=j: thunk()[j]), s) for j, s in enumerate(shapes)]
        if name in CALLS:
            sub = prm[CALLS[name]]
            jaxpr, consts = (sub.jaxpr, sub.consts) if hasattr(sub, "consts") else (sub, ())
            outs = self.run(jaxpr, consts, ins[len(ins) - len(jaxpr.invars):], [live] * len(jaxpr.outvars))
            return [Dep(d.g, VAR if d.g is not None else d.kind, d.value, s, d.zero) for d, s in zip(outs, shapes)]
        if name == "cond":
            branches = [self.run(b.jaxpr, b.consts, ins[1:], [live] * len(b.jaxpr.outvars)) for b in prm["branches"]]
            return [self._var(self._union([o[j] for o in branches], s), s) for j, s in enumerate(shapes)]
        if eqn.primitive.multiple_results:       # split: its parts' dependencies
            return [self._var(x, s) for x, s in zip(self.structural(name, prm, ins, shapes[0], live), shapes)]
        g, zero = self.rule(name, prm, ins, shapes[0], live)
        if zero is not None:
            zero = np.array(np.broadcast_to(zero, shapes[0]))
        return [self._var(g, shapes[0], zero)]

    def _var(self, g, shape, zero=None):
        if zero is not None and g is not None:
            g = g & ~zero[..., None]
        return Dep(g if g is not None and g.any() else None, VAR, None, shape,
                   zero if zero is not None and zero.any() else None)

    def zeros_of(self, d: Dep, shape=None):
        """(shape,) bool: the elements of d known to be 0 (a constant's or an argument function's by value)."""
        shape = d.shape if shape is None else shape
        if d.kind < VAR:
            return np.broadcast_to(np.asarray(d.value()) == 0, shape)
        return np.zeros(shape, bool) if d.zero is None else np.broadcast_to(d.zero, shape)

    def _union(self, deps, shape):
        out = self.zeros(shape)
        for d in deps:
            if d.g is not None:
                out = out | np.broadcast_to(d.g, out.shape)
        return out

    # -- the rules --------------------------------------------------------------------------------------
    def rule(self, name, prm, ins, shape, live):
        """(dependencies, known zeros) of a primitive's output (lists of them for several outputs)."""
        if name in ZERO_DERIVATIVE:
            return None, None
        if name == "convert_element_type":
            float_out = np.issubdtype(np.dtype(prm["new_dtype"]), np.inexact)
            return (ins[0].g, self.zeros_of(ins[0])) if float_out else (None, None)
        if name in ("add", "sub", "add_any", "max", "min", "clamp"):
            return self._union(ins, shape), np.logical_and.reduce([self.zeros_of(d, shape) for d in ins])
        if name in PIECEWISE_LINEAR:         # neg, abs, copy, …: f(0) = 0
            return self._union(ins, shape), self.zeros_of(ins[0], shape) if len(ins) == 1 else None
        if name == "mul":
            a, b = ins
            zero = self.zeros_of(a, shape) | self.zeros_of(b, shape)
            if live and a.g is not None and b.g is not None:
                keep = ~zero[..., None]
                self.couple(self.full(a, shape) & keep, self.full(b, shape) & keep)
            return self._union(ins, shape), zero
        if name == "div":
            a, b = ins
            zero = self.zeros_of(a, shape)
            u = self._union(ins, shape) & ~zero[..., None]
            if live and b.g is not None:
                self.couple(u, self.full(b, shape) & ~zero[..., None])
            return u, zero
        if name == "integer_pow":
            y = prm["y"]
            if y == 0:
                return None, None
            zero = self.zeros_of(ins[0], shape) if y > 0 else None
            if live and y != 1:
                self.couple(self.full(ins[0], shape), self.full(ins[0], shape))
            return ins[0].g, zero
        if name in NONLINEAR:
            u = self._union(ins, shape)
            if live:
                self.couple(u, u)
            return u, None
        if name == "select_n":
            pred, cases = ins[0], ins[1:]
            if pred.kind == CONST:
                which = np.broadcast_to(np.asarray(pred.value()).astype(int), shape)
                stack = np.stack([self.full(c, shape) for c in cases])
                zeros = np.stack([self.zeros_of(c, shape) for c in cases])
                return (np.take_along_axis(stack, which[None, ..., None], 0)[0],
                        np.take_along_axis(zeros, which[None], 0)[0])
            return self._union(cases, shape), np.logical_and.reduce([self.zeros_of(c, shape) for c in cases])
        return self.structural(name, prm, ins, shape, live)

    def structural(self, name, prm, ins, shape, live):
        """Operations that move, copy or reduce elements: dependencies and known zeros moved alike."""
        if name == "dot_general":
            return self.dot(prm, ins, live), None
        if name in ("gather", "dynamic_slice", "pad", "dynamic_update_slice"):
            index_operands = ins[1:] if name in ("gather", "dynamic_slice") else ins[2:]
            if any(d.kind != CONST for d in index_operands):
                raise Unsupported(f"{name} at indices that depend on the arguments")
        g = move(name, prm, [self.full(d) for d in ins], ins, shape, np.any)
        z = move(name, prm, [self.zeros_of(d)[..., None] for d in ins], ins, shape, np.all)
        if isinstance(g, list):
            return g
        return g, z[..., 0]

    def dot(self, prm, ins, live):
        (lc, rc), (lb, rb) = prm["dimension_numbers"]
        a, b = ins
        la, lb_ = len(a.shape), len(b.shape)
        letters = iter("abcdefghijklmnopqrstuvwx")
        sa, sb = [None] * la, [None] * lb_
        for i, j in zip(lb, rb):
            sa[i] = sb[j] = next(letters)
        for i, j in zip(lc, rc):
            sa[i] = sb[j] = next(letters)
        sa = [c or next(letters) for c in sa]
        sb = [c or next(letters) for c in sb]
        out = [sa[i] for i in lb] + [c for i, c in enumerate(sa) if i not in lb and i not in lc] + \
              [c for i, c in enumerate(sb) if i not in rb and i not in rc]
        A, B = "".join(sa), "".join(sb)
        O = "".join(out)

        def mask(d):
            if d.kind < VAR:
                return (np.asarray(d.value()) != 0).astype(np.float32)
            return np.ones(d.shape, np.float32)

        g = None
        if a.g is not None:
            g = np.einsum(f"{A}z,{B}->{O}z", a.g.astype(np.float32), mask(b)) > 0
        if b.g is not None:
            gb = np.einsum(f"{A},{B}z->{O}z", mask(a), b.g.astype(np.float32)) > 0
            g = gb if g is None else g | gb
        if live and a.g is not None and b.g is not None:
            ka = "".join(sa[i] for i in (*lb, *lc))
            kb = "".join(sb[j] for j in (*rb, *rc))
            ua = np.einsum(f"{A}z->{ka}z", a.g.astype(np.float32)) > 0
            ub = np.einsum(f"{B}z->{kb}z", b.g.astype(np.float32)) > 0
            self.couple(ua, ub)
        return g


def _differentiable(name, j):
    """Whether operand j of the primitive carries derivatives (not a predicate, an index or a start)."""
    if name == "select_n":
        return j > 0
    if name in ("gather", "dynamic_slice"):
        return j == 0
    if name == "dynamic_update_slice":
        return j < 2
    return name not in ZERO_DERIVATIVE


def patterns(fn, n, z, *args):
    """Sparsity of fn(z, *args) → a tuple of arrays, z of size n.

    Returns (jacobians, hessian): for each output of shape S, a bool array S + (n,) (its entries' dependence
    on z: the Jacobian's pattern), and the (n, n) bool symmetric pattern of the Hessian of any weighted sum of
    the outputs.  Raises Unsupported where the jaxpr holds what has no rule here."""
    closed = jax.make_jaxpr(fn)(z, *args)
    leaves = jax.tree_util.tree_leaves(args)
    if len(closed.jaxpr.invars) != 1 + len(leaves):
        raise Unsupported("z must be one array")
    t = _Tracer(n)
    deps = [Dep(np.eye(n, dtype=bool), VAR, None, (n,))]
    deps += [Dep(None, PARAM, (lambda v=np.asarray(v): v), np.shape(v)) for v in leaves]
    outs = t.run(closed.jaxpr, closed.consts, deps, [True] * len(closed.jaxpr.outvars))
    return [t.full(d) for d in outs], t.hessian()
