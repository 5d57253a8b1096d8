"""Matrix products on fixed COO patterns, in JAX (jittable, vmappable over the values)."""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True, eq=False)
class COO:
    """A fixed pattern (rows, cols) of an (m, n) matrix; `symmetric` means the upper triangle of one."""

    rows: np.ndarray
    cols: np.ndarray
    shape: tuple
    symmetric: bool = False

    def matvec(self, data, x):
        out = jax.ops.segment_sum(data * x[self.cols], self.rows, num_segments=self.shape[0])
        if self.symmetric:
            off = jnp.where(self.rows != self.cols, data, 0.0)
            out = out + jax.ops.segment_sum(off * x[self.rows], self.cols, num_segments=self.shape[1])
        return out

    def rmatvec(self, data, y):
        """Aᵀy."""
        return jax.ops.segment_sum(data * y[self.rows], self.cols, num_segments=self.shape[1])

    def dense(self, data):
        out = jnp.zeros(self.shape, data.dtype).at[self.rows, self.cols].add(data)
        if self.symmetric:
            off = jnp.where(self.rows != self.cols, data, 0.0)
            out = out.at[self.cols, self.rows].add(off)
        return out

    def row_absmax(self, data):
        a = jnp.abs(data)
        r = jax.ops.segment_max(a, self.rows, num_segments=self.shape[0])
        if self.symmetric:
            r = jnp.maximum(r, jax.ops.segment_max(a, self.cols, num_segments=self.shape[1]))
        return jnp.maximum(r, 0.0)

    def col_absmax(self, data):
        if self.symmetric:
            return self.row_absmax(data)
        return jnp.maximum(jax.ops.segment_max(jnp.abs(data), self.cols, num_segments=self.shape[1]), 0.0)
