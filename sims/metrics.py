"""Per-rollout metrics (docs/simulation.md, "Metrics"), vectorised over any leading batch axes of a Trace.

peak force, impulse, contact duration, contact lost (after first contact, a gap over 1 mm for
over 20 ms), halted (at the end the object is slower than 2 cm/s and against the tip, gap under
1 mm — an object drifting off slowly after losing contact is not halted — with the end-effector
inside the workspace throughout, 1 cm tolerance), force tracking error against the plan, and diverged
(NaN, or the tip sunk over 5 mm into the box: the bodies passed through each other). A
diverged rollout is never a success.
"""
from __future__ import annotations

import numpy as np

from sims.controller import CONTACT_FORCE
from sims.trace import Trace

LOST_GAP, LOST_TIME = 1e-3, 0.02        # m, s
HALT_SPEED, WORKSPACE_TOL = 0.02, 0.01  # m/s, m
PASS_THROUGH = 5e-3                     # m of penetration


def gap(trace: Trace, normal, half_size):
    """Signed tip–face distance d = −n·(c − y) − b at each step."""
    return -((trace.c - trace.y) * normal).sum(-1) - half_size


def longest_run(mask):
    """Length (in steps) of the longest run of True along the last axis."""
    idx = np.arange(mask.shape[-1])
    last_false = np.maximum.accumulate(np.where(mask, -1, idx), axis=-1)
    return np.max(np.where(mask, idx - last_false, 0), axis=-1, initial=0)


def evaluate(trace: Trace, timestep, normal, half_size, workspace_lo, workspace_hi, planned_force=None) -> dict:
    """Metrics as numpy arrays of the batch shape. planned_force: (T,) or batch × T, the plan's n·f per step."""
    f = np.nan_to_num(trace.force)
    d = gap(trace, np.asarray(normal), half_size)
    touching = f > CONTACT_FORCE
    touched = np.logical_or.accumulate(touching, axis=-1)
    finite = np.all(np.isfinite(trace.y), axis=(-1, -2)) & np.all(np.isfinite(trace.c), axis=(-1, -2)) \
        & np.all(np.isfinite(trace.force), axis=-1)
    diverged = ~finite | np.any(np.nan_to_num(d, nan=-1.0) < -PASS_THROUGH, axis=-1)
    lost = longest_run(touched & (d > LOST_GAP)) * timestep > LOST_TIME
    lo, hi = np.asarray(workspace_lo) - WORKSPACE_TOL, np.asarray(workspace_hi) + WORKSPACE_TOL
    inside = np.all((trace.c >= lo) & (trace.c <= hi), axis=(-1, -2))
    halted = (np.linalg.norm(trace.yd[..., -1, :], axis=-1) < HALT_SPEED) & (d[..., -1] <= LOST_GAP) & inside & ~diverged
    out = {"peak_force": f.max(-1), "impulse": f.sum(-1) * timestep,
           "contact_duration": touching.sum(-1) * timestep, "contact_lost": lost,
           "halted": halted, "diverged": diverged, "success": halted & ~lost & ~diverged}
    if planned_force is not None:
        err = f - planned_force
        out["force_rms_error"] = np.sqrt(np.mean(err**2, axis=-1))
        out["force_max_error"] = np.abs(err).max(-1)
    return out
