"""Branches that stay branches under `jax.vmap`: work that a batch skips when no member needs it.

`jax.vmap` turns a `lax.cond` on a batched predicate into a select that runs both branches for
every member.  `when(pred, f, old)` is `f()` where pred holds, else `old`, through a `lax.cond`
on "any member's pred" (`any_member`, a custom batching rule that reduces over the mapped axis):
a batch pays for `f` only in the steps where some member asks for it.  Unbatched it is
`lax.cond(pred, f, lambda: old)`.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp


@jax.custom_batching.custom_vmap
def any_member(pred):
    """pred itself; under vmap, one unbatched "any member's pred"."""
    return pred


@any_member.def_vmap
def _any_member_vmap(axis_size, in_batched, pred):
    return (jnp.any(pred) if in_batched[0] else pred), False


def when(pred, f, old):
    """f() where pred, else old (pytrees of one structure); f runs only if some member's pred holds."""
    pick = lambda: jax.tree_util.tree_map(lambda a, b: jnp.where(pred, a, b), f(), old)
    return jax.lax.cond(any_member(pred), pick, lambda: old)
