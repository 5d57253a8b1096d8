"""What a rollout records (Trace), and what the engines share to record it: the contact force, float32 casts.

The contact force is MuJoCo's contact solution (the constraint force of the one tip–object pair,
condim 1) projected on the contact normal n, read from MJX data (`mjx_normal_force`) or from
MuJoCo's C data (`c_normal_force`).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from sims import controller


class Trace(NamedTuple):
    """One row per physics step, recorded after the step (at time (k+1)·timestep)."""
    y: np.ndarray      # (..., T, ν) object position
    yd: np.ndarray     # (..., T, ν)
    c: np.ndarray      # (..., T, ν) tip point (the plan's c)
    cd: np.ndarray     # (..., T, ν)
    force: np.ndarray  # (..., T) normal contact force on the object, n·f


def f32(tree):
    """Cast a pytree's floating arrays to float32 (MJX runs in float32)."""
    return jax.tree.map(lambda a: a.astype(jnp.float32) if jnp.issubdtype(a.dtype, jnp.floating) else a, tree)


def f32_batch(refs, steps, segment):
    """B references stacked in float32 for a segmented MJX advance of `steps` physics steps (a multiple of `segment`)."""
    if steps % segment:
        raise ValueError(f"steps ({steps}) must be a multiple of the segment ({segment})")
    return jax.tree.map(lambda a: jnp.asarray(a, jnp.float32), controller.stack(refs))


def segments(refs, steps, segment, run) -> list:
    """Advance an MJX stepper `steps` physics steps, one compiled segment at a time, in float32: `run(batch)`
    runs one segment of the stacked references (`f32_batch`) and returns its rows; the rows of every segment,
    in order, each a list of float64 arrays (B, segment, ...)."""
    batch = f32_batch(refs, steps, segment)
    with jax.enable_x64(False):
        return [[np.asarray(a, np.float64) for a in run(batch)] for _ in range(steps // segment)]


def mjx_normal_force(d, normal):
    """n·f on the object from MJX's contact solution (one condim-1 pair: one constraint row)."""
    con = d._impl.contact
    return d._impl.efc_force[con.efc_address[0]] * (con.frame[0, 0] @ normal)


def c_normal_force(d, normal):
    """n·f on the object from MuJoCo's contact solution in MjData d (0 when the pair is apart)."""
    if d.ncon == 0:
        return 0.0
    return float(d.efc_force[d.contact.efc_address[0]] * (d.contact.frame[0, :3] @ normal))
