"""References as a robot receives them: a hold, plans streamed at the controller's rate, plans swapped in flight.

A Reference (sims.controller) has one row per physics step from t = 0. `hold` keeps the tip
still and stiff at a point (before a plan arrives). `stream` samples a reference at the
streaming rate (the paper: 200 Hz) and interpolates between the samples, as an impedance
controller running faster than its set-points does: the tip point (and an arm's joint angles) by
the cubic through the samples' positions and velocities, its velocity and acceleration that
cubic's derivatives (so that the played position, velocity and feed-forward agree: linear
interpolation of each left the tip 0.1 mm and 5 mm/s off its reference after a turn at a_max),
every other field linearly. `splice` switches to a newer
plan from a step on, blending the rows over a short window so that the command has no jump
(a re-plan starts from the old reference's position and velocity at the switch, so that only
accelerations and forces need the blend). Every per-row field is streamed and blended alike, the
joint rows of an arm's reference (sims.arm.controller.ArmReference) included.
"""
from __future__ import annotations

import numpy as np

from sims.controller import Reference, hermite, playback

STREAM_RATE = 200.0    # Hz (the paper's control rate)
BLEND = 0.02           # s: the window over which a newer plan takes over
ROWS = ("c", "cd", "cdd", "fn", "stiffness", "damping", "q", "qd", "qdd")   # per-row fields (the arm adds q, q̇, q̈)
CURVES = (("c", "cd", "cdd"), ("q", "qd", "qdd"))   # (position, velocity, acceleration) rows streamed as one cubic


def _rows(ref):
    return [f for f in ROWS if f in ref._fields]


def hold(c, normal, mass, timestep, steps, k_free=5000.0, ee_mass=2.0) -> Reference:
    """The tip held stiffly at c for `steps` rows (no force, free-motion gains)."""
    c = np.asarray(c, np.float64)
    z = np.zeros((2, len(c)))
    return playback(np.array([0.0, 1.0]), np.stack([c, c]), z, np.zeros(2), np.zeros(2), np.full(2, np.nan),
                    normal, mass, timestep, steps, k_free, ee_mass)


def stream(ref: Reference, timestep, rate=STREAM_RATE) -> Reference:
    """The reference sampled every 1/rate (from row 0) and linearly interpolated between the samples."""
    every = int(round(1.0 / (rate * timestep)))
    steps = ref.fn.shape[0]
    k = np.arange(steps)
    at = np.arange(0, steps, every)
    if at[-1] != steps - 1:
        at = np.append(at, steps - 1)

    def lin(a):
        a = np.asarray(a)
        if a.ndim == 1:
            return np.interp(k, at, a[at]).astype(a.dtype)
        return np.stack([np.interp(k, at, a[at, j]) for j in range(a.shape[1])], 1).astype(a.dtype)

    out = {f: lin(getattr(ref, f)) for f in _rows(ref)}
    for p, v, acc in CURVES:
        if p in out:
            pos, vel = np.asarray(getattr(ref, p)), np.asarray(getattr(ref, v))
            out[p], out[v], out[acc] = (x.astype(pos.dtype) for x in hermite(
                k * timestep, at * timestep, pos[at].astype(np.float64), vel[at].astype(np.float64)))
    return ref._replace(**out)


def splice(old: Reference, new: Reference, k, timestep, blend=BLEND) -> Reference:
    """Rows of `old` before step k, of `new` from k + blend on, a linear cross-fade in between.

    `new` is a full-length Reference whose rows before k are ignored. The scalars (k_free,
    normal, contact time, speed) come from `new`."""
    steps = old.fn.shape[0]
    w = np.clip((np.arange(steps) - k) / max(blend / timestep, 1.0), 0.0, 1.0).astype(np.float32)
    w[:k] = 0.0

    def mix(a, b):
        ww = w if a.ndim == 1 else w[:, None]
        return (1 - ww) * a + ww * b

    return new._replace(**{f: mix(getattr(old, f), getattr(new, f)) for f in _rows(new)})
