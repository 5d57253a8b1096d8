"""Jaxpr primitives on concrete NumPy arrays: equations evaluated at constants, and the moves of element arrays.

`evaluate(eqn, values)` computes one equation's outputs at concrete inputs (NumPy where cheap, else the
primitive itself, which JAX compiles first); `move(name, params, arrays, ...)` applies a structural
primitive (reshape, broadcast, slice, gather at constant indices, reductions...) to per-operand arrays
with one trailing axis, as `solvers.sparsity` does to dependency and known-zero arrays.
"""
from __future__ import annotations

import jax
import numpy as np


class Unsupported(Exception):
    """The jaxpr holds what the propagation has no rule for (named in the message)."""


_REDUCTIONS = {"reduce_sum", "reduce_max", "reduce_min", "reduce_and", "reduce_or"}

_NUMPY = {"add": np.add, "sub": np.subtract, "mul": np.multiply, "neg": np.negative, "lt": np.less, "le": np.less_equal,
         "gt": np.greater, "ge": np.greater_equal, "eq": np.equal, "ne": np.not_equal, "max": np.maximum,
         "min": np.minimum, "and": np.logical_and, "or": np.logical_or, "not": np.logical_not, "abs": np.abs}


def move(name, prm, arrays, ins, shape, reduce):
    """The primitive applied to per-operand arrays of the operands' shapes plus one trailing axis."""
    g, x = arrays[0], ins[0]
    k, nd = g.shape[-1], len(x.shape)
    if name == "reshape":
        return g.reshape(tuple(shape) + (k,))
    if name == "broadcast_in_dim":          # the trailing axis kept as the last dimension
        return _broadcast({"shape": (*shape, k), "broadcast_dimensions": (*prm["broadcast_dimensions"], len(shape))}, g)
    if name == "squeeze":
        return np.squeeze(g, axis=tuple(prm["dimensions"]))
    if name == "transpose":
        return g.transpose(tuple(prm["permutation"]) + (nd,))
    if name == "rev":
        return np.flip(g, axis=tuple(prm["dimensions"]))
    if name == "slice":
        strides = prm["strides"] or (1,) * nd
        return g[tuple(slice(a, b, s) for a, b, s in zip(prm["start_indices"], prm["limit_indices"], strides))]
    if name == "concatenate":
        return np.concatenate(arrays, prm["dimension"])
    if name == "stack":
        return np.stack(arrays, prm["axis"])
    if name == "split":
        return np.split(g, np.cumsum(prm["sizes"])[:-1], axis=prm["axis"])
    if name in _REDUCTIONS:
        return reduce(g, axis=tuple(prm["axes"]))
    if name in ("cumsum", "cummax", "cummin"):
        ax, op = prm["axis"], (np.logical_or if reduce is np.any else np.logical_and)
        h = np.flip(g, ax) if prm["reverse"] else g
        h = op.accumulate(h, axis=ax)
        return np.flip(h, ax) if prm["reverse"] else h
    iota = np.arange(int(np.prod(x.shape, dtype=int)), dtype=np.int64).reshape(x.shape)
    if name == "gather":                  # the index map: the gather of the operand's flat element indices
        fill = {"fill_value": -1} if "fill_value" in prm else {}
        return _take(g, np.asarray(jax.lax.gather_p.bind(iota, ins[1].value(), **{**prm, **fill})))
    if name == "dynamic_slice":           # XLA clamps the starts into the operand
        sizes = prm["slice_sizes"]
        starts = [min(max(int(np.asarray(d.value())), 0), dim - n) for d, dim, n in zip(ins[1:], x.shape, sizes)]
        return g[tuple(slice(s, s + n) for s, n in zip(starts, sizes))]
    if name == "pad":
        idx = np.asarray(jax.lax.pad_p.bind(iota, np.int64(-1), **prm))
        return np.where((idx < 0)[..., None], np.broadcast_to(arrays[1], idx.shape + (k,)), _take(g, idx))
    if name == "dynamic_update_slice":
        upd = ins[1]
        starts = [min(max(int(np.asarray(d.value())), 0), dim - n) for d, dim, n in zip(ins[2:], x.shape, upd.shape)]
        out = np.array(g)
        out[tuple(slice(s, s + n) for s, n in zip(starts, upd.shape))] = arrays[1]
        return out
    raise Unsupported(f"no sparsity rule for the primitive {name!r}")


def _take(g, idx):
    """Rows of g (flattened to its last axis) at idx; False where idx < 0 (a fill)."""
    flat = g.reshape(-1, g.shape[-1])
    out = flat[np.clip(idx, 0, None)]
    out[idx < 0] = False
    return out


def _broadcast(prm, x):
    idx = [1] * len(prm["shape"])
    for i, d in enumerate(prm["broadcast_dimensions"]):
        idx[d] = x.shape[i]
    return np.broadcast_to(x.reshape(idx), prm["shape"])


# shape operations evaluated in NumPy (each one JAX evaluates eagerly is compiled first)
_SHAPED = {"broadcast_in_dim": _broadcast,
                 "reshape": lambda prm, x: x.reshape(prm["new_sizes"]),
                 "squeeze": lambda prm, x: np.squeeze(x, tuple(prm["dimensions"])),
                 "transpose": lambda prm, x: x.transpose(prm["permutation"])}


def evaluate(eqn, values):
    """The outputs (a list) of one equation at concrete inputs: NumPy for the cheap ones, else JAX."""
    name = eqn.primitive.name
    if name in _NUMPY:
        out = _NUMPY[name](*values)
    elif name == "convert_element_type":
        out = np.asarray(values[0]).astype(eqn.params["new_dtype"])
    elif name == "select_n":
        out = np.choose(np.asarray(values[0]).astype(int), values[1:])
    elif name in _SHAPED:
        out = _SHAPED[name](eqn.params, *map(np.asarray, values))
    elif name in ("div", "pow") and all(np.issubdtype(np.asarray(v).dtype, np.floating) for v in values):
        out = (np.divide if name == "div" else np.power)(*values)
    else:
        params = eqn.primitive.get_bind_params(eqn.params)
        subfuns, params = params if isinstance(params, tuple) else ((), params)     # older JAX: (subfuns, params)
        out = eqn.primitive.bind(*subfuns, *values, **params)
    out = out if eqn.primitive.multiple_results else [out]
    return [np.asarray(o).astype(v.aval.dtype) for o, v in zip(out, eqn.outvars)]
