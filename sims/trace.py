"""What a rollout records (Trace), and the float32 casts and contact-force read-out shared by the MJX engines."""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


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


def contact_normal_force(d, normal):
    """n·f on the object from MJX's contact solution (one condim-1 pair: one constraint row)."""
    con = d._impl.contact
    return d._impl.efc_force[con.efc_address[0]] * (con.frame[0, 0] @ normal)
