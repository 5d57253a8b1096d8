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
accelerations and forces need the blend): the tip's curve switches to the new plan at once, with what
it starts off from the old one faded out as one curve (position, velocity, acceleration: a linear blend
of each is no curve, and left the arm's tip 1.7 mm behind its reference after the hold's hand-over to
the first plan), the forces and gains cross-faded. Every per-row field is streamed and spliced alike,
the joint rows of an arm's reference (sims.arm.controller.ArmReference: q, q̇, q̈) included.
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
    """Rows of `old` before step k, of `new` from k on, what `new` starts off from `old` faded out over `blend`.

    A curve (position x, velocity ẋ, acceleration: CURVES) takes `new` from k on plus the offset
    e(τ) = Δ₀ + Δ̇₀ τ (Δ₀, Δ̇₀: old − new at k, τ = t − t_k) faded out by g = 1 − w, w the quintic
    smoothstep over the blend (w, ẇ, ẅ zero at its ends), differentiated as one curve:
    x = x_new + g e, ẋ = ẋ_new + g Δ̇₀ + ġ e, ẍ = ẍ_new + 2 ġ Δ̇₀ + g̈ e; so the played position,
    velocity and feed-forward agree through the switch, and a plan that starts at the old command's
    position and velocity (a re-plan) takes over at once, its acceleration from k on. Every other per-row
    field (force, gains) is cross-faded linearly in w. `new` is a full-length Reference whose rows
    before k are ignored. The scalars (k_free, normal, contact time, speed) come from `new`."""
    steps = old.fn.shape[0]
    h = max(blend / timestep, 1.0) * timestep                     # the blend's length [s]
    tau = np.maximum(np.arange(steps) - k, 0) * timestep
    s = np.clip(tau / h, 0.0, 1.0)
    g = 1.0 - s**3 * (10 - 15 * s + 6 * s**2)
    dg = -30 * s**2 * (1 - s) ** 2 / h
    ddg = -60 * s * (1 - s) * (1 - 2 * s) / h**2
    before = np.arange(steps) < k

    def col(weight, like):
        return weight if like.ndim == 1 else weight[:, None]

    def f64(ref, f):
        return np.asarray(getattr(ref, f), np.float64)

    out = {f: f64(old, f) + col(1.0 - g, f64(old, f)) * (f64(new, f) - f64(old, f)) for f in _rows(new)}
    for p, v, acc in CURVES:
        if p not in out:
            continue
        d0, dd0 = f64(old, p)[k] - f64(new, p)[k], f64(old, v)[k] - f64(new, v)[k]
        e = d0 + tau[:, None] * dd0
        out[p] = f64(new, p) + col(g, e) * e
        out[v] = f64(new, v) + col(g, e) * dd0 + col(dg, e) * e
        out[acc] = f64(new, acc) + 2 * col(dg, e) * dd0 + col(ddg, e) * e
        for f in (p, v, acc):
            out[f][before] = f64(old, f)[before]
    return new._replace(**{f: out[f].astype(np.asarray(getattr(new, f)).dtype) for f in out})
