"""The impedance controller that plays a plan, and the compliance-only baseline.

u = K (c_ref − c) + B (ċ_ref − ċ) + m_e c̈_ref, computed at every physics step. Until a contact
force is actually measured the controller stays stiff (K_free, no force offset), so a late or
early object does not meet a soft end-effector in the air; from then on it takes the stage's
K_l = M α_l², B_l = 2 sqrt(M K_l), and a reference pushed into the object by the planned
deformation, c_ref = c_plan + (n·f_plan / K) n, so that the spring delivers the planned force.
Once the plan is over the end-effector holds its last position, with no force offset.

Which row of the reference drives a step is the playback's choice (PLAYBACKS): "time" plays
row k at step k; "trigger" does so until contact is measured, then jumps to the plan's contact
time with the reference shifted by the tip's offset from the planned contact point (the contact
stage starts on the measured contact); "progress" indexes the plan by the object's measured
progress along n (sampled every SENSING_PERIOD) until contact, then runs at the rate s measured
then, with K s², B s and forces s²: the exact time-scaling of the plan to the true speed
(positions unchanged, accelerations and forces ×s²); "touch" is "trigger" whose reference, if the
plan's contact time passes with no contact measured, coasts on from the plan's contact row with the
object's planned deceleration (`coast`; after GUARD_DELAY, GUARD more) and no force until the touch, and then takes the plan's
contact stage at its own time, shifted to where the tip is (the tip met the object at its coasting
speed, not braking with the plan; the object still ends where the plan halts it).

A reference is plain arrays (one row per physics step) so that rollouts can vmap over it;
`control` takes the array module (numpy for the C engine, jax.numpy for MJX), so both engines
run the same law.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

CONTACT_FORCE = 0.1   # N: a measured normal force above this counts as contact (latches the stage gains)
GUARD_DELAY, GUARD = 0.5, 0.05    # s, m/s²: a "touch" coast this long slows on by GUARD more than the planned object,
                                  # so that an object the tip had outrun (a speed estimated high) still catches it; twice
                                  # the longest coast the experiment plans for (a 1 mm margin closed at 4 mm/s), so that the
                                  # guard does not speed up the touch of an object that comes as planned
FORCE_RAMP = 0.02  # s: in the "touch" playback the contact stage's planned force fades in over this long from the latch
                   # (a touch later than planned meets a plan whose force has already risen: as a step, its contact
                   # force overshot it 2.4x; the ramp withholds ½ n·f FORCE_RAMP of impulse, 0.6 % of a 20 kg object's
                   # at 0.88 m/s)
SENSING_PERIOD = 0.01  # s: the object's position is measured at 100 Hz (the paper's sensing rate)
PLAYBACKS = ("time", "trigger", "progress", "touch")


class Reference(NamedTuple):
    c: np.ndarray          # (T, ν) planned tip point
    cd: np.ndarray         # (T, ν)
    cdd: np.ndarray        # (T, ν) feed-forward acceleration
    fn: np.ndarray         # (T,) planned normal force n·f
    stiffness: np.ndarray  # (T,) K once in contact
    damping: np.ndarray    # (T,) B once in contact
    k_free: np.ndarray     # () stiffness before contact is measured
    b_free: np.ndarray     # ()
    normal: np.ndarray     # (ν,) contact normal n
    contact_time: np.ndarray = np.float32(0.0)  # () the plan's first contact time ("trigger")
    speed: np.ndarray = np.float32(1.0)         # () the planned object speed along −n ("progress")
    coast: np.ndarray = np.float32(0.0)         # (ν,) the planned object's acceleration before contact ("touch")


class Clock(NamedTuple):
    """The playback state: plan time τ = rate·t before contact, τ0 + rate·(t − t0) after."""
    latched: np.ndarray   # () contact measured
    rate: np.ndarray      # () plan seconds per second (s)
    t0: np.ndarray        # () time of the latch
    tau0: np.ndarray      # () plan time at the latch
    offset: np.ndarray    # (ν,) reference shift from the latch ("trigger")


def start_clock(xp, dim) -> Clock:
    z = xp.zeros(())
    return Clock(xp.zeros((), bool), xp.ones(()), z, z, xp.zeros(dim))


def plan_time(clock: Clock, t):
    return clock.tau0 * clock.latched + clock.rate * (t - clock.t0 * clock.latched)


def sampler(xp, clock: Clock, t, timestep, rows):
    """at(a): the row of a (rows × …) at the clock's plan time, linear between rows."""
    u = xp.clip(plan_time(clock, t) / timestep, 0.0, rows - 1.0)
    i = xp.minimum(xp.floor(u).astype(int), rows - 2)
    w = u - i
    return lambda a: a[i] * (1 - w) + a[i + 1] * w


def contact_row(xp, ref: Reference, timestep):
    """() the row of the plan's contact time (the nearest)."""
    return xp.clip(xp.round(ref.contact_time / timestep).astype(int), 0, ref.fn.shape[0] - 1)


def coasting(xp, ref: Reference, clock: Clock, t, timestep):
    """() whether the "touch" playback coasts at t: the plan's contact row passed, no contact measured yet (a
    reference without a planned contact, contact_time 0 — a hold, the compliance baseline — never coasts)."""
    return ~clock.latched & (ref.contact_time > 0) & (t > contact_row(xp, ref, timestep) * timestep)


def touch_force(xp, ref: Reference, clock: Clock, t, timestep, fn):
    """The planned force fn the "touch" playback applies at t: none while `coasting`, then faded in from 0 over
    FORCE_RAMP from the latch."""
    ramp = xp.where(clock.latched, xp.clip((t - clock.t0) / FORCE_RAMP, 0.0, 1.0), 1.0)
    return xp.where(coasting(xp, ref, clock, t, timestep), 0.0, fn) * ramp


def row_at(xp, ref: Reference, clock: Clock, t, timestep, coast=False) -> Reference:
    """The reference row at the clock's plan time (linear between rows), scaled for its rate (rate 1: unscaled).

    coast (the "touch" playback): while `coasting`, the tip's row goes on from the plan's contact row
    with the planned object's acceleration `ref.coast`, no planned force; once latched, the planned force
    fades in over FORCE_RAMP."""
    at = sampler(xp, clock, t, timestep, ref.fn.shape[0])
    s = clock.rate
    row = ref._replace(c=at(ref.c) + clock.offset, cd=at(ref.cd) * s, cdd=at(ref.cdd) * s**2, fn=at(ref.fn) * s**2,
                       stiffness=at(ref.stiffness) * s**2, damping=at(ref.damping) * s)
    if not coast:
        return row
    row = row._replace(fn=touch_force(xp, ref, clock, t, timestep, row.fn))
    late = coasting(xp, ref, clock, t, timestep)
    i = contact_row(xp, ref, timestep)
    tau = xp.maximum(t - i * timestep, 0.0)
    g = xp.maximum(tau - GUARD_DELAY, 0.0)                  # the guard's time
    guard = GUARD * ref.normal                              # slowing along the motion −n: towards n
    c = ref.c[i] + ref.cd[i] * tau + 0.5 * ref.coast * tau**2 + 0.5 * guard * g**2
    cd = ref.cd[i] + ref.coast * tau + guard * g
    cdd = ref.coast + guard * (g > 0)
    return row._replace(c=xp.where(late, c, row.c), cd=xp.where(late, cd, row.cd),
                        cdd=xp.where(late, cdd + 0.0 * row.cdd, row.cdd))


def sense(xp, playback, ref: Reference, clock: Clock, k, timestep, progress) -> Clock:
    """Before contact, at each sample, "progress" sets the rate to the measured progress / planned progress."""
    if playback != "progress":
        return clock
    every = int(round(SENSING_PERIOD / timestep))
    t = k * timestep
    sample = (k % every == 0) & (k > 0) & ~clock.latched
    return clock._replace(rate=xp.where(sample, progress / (ref.speed * xp.maximum(t, timestep)), clock.rate))


def latch(xp, playback, ref: Reference, clock: Clock, t, c, force, timestep) -> Clock:
    """After a step ending at t: on the first measured contact fix the clock ("trigger": jump to the planned contact,
    shifted; "touch": so if the touch is early, else the plan's own time, shifted to the coasting tip)."""
    new = ~clock.latched & (force > CONTACT_FORCE)
    if playback in ("trigger", "touch"):
        i = contact_row(xp, ref, timestep)
        tau0 = ref.contact_time
        if playback == "touch":
            late = t > i * timestep
            tau0 = xp.where(late, t, tau0)
            i = xp.where(late, xp.clip(xp.round(t / timestep).astype(int), 0, ref.fn.shape[0] - 1), i)
        offset = xp.where(new, c - ref.c[i], clock.offset)
    else:
        tau0, offset = clock.rate * t, clock.offset
    return clock._replace(latched=clock.latched | new, t0=xp.where(new, t, clock.t0),
                          tau0=xp.where(new, tau0, clock.tau0), offset=offset)


def control(xp, ref_t: Reference, c, cd, latched, ee_mass):
    """The actuator force at one step; ref_t holds that step's row of a Reference."""
    k = xp.where(latched, ref_t.stiffness, ref_t.k_free)
    b = xp.where(latched, ref_t.damping, ref_t.b_free)
    push = xp.where(latched, ref_t.fn / k, 0.0)
    c_ref = ref_t.c + push * ref_t.normal
    return k * (c_ref - c) + b * (ref_t.cd - cd) + ee_mass * ref_t.cdd


def hermite(t, knots, p, v):
    """Cubic Hermite interpolation of values p with derivatives v at knots, and its first two derivatives, at times t."""
    i = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    h = (knots[i + 1] - knots[i])[:, None]
    s = np.clip((t - knots[i])[:, None] / h, 0.0, 1.0)
    p0, p1, v0, v1 = p[i], p[i + 1], v[i] * h, v[i + 1] * h
    val = (2 * s**3 - 3 * s**2 + 1) * p0 + (s**3 - 2 * s**2 + s) * v0 + (-2 * s**3 + 3 * s**2) * p1 + (s**3 - s**2) * v1
    der = ((6 * s**2 - 6 * s) * p0 + (3 * s**2 - 4 * s + 1) * v0 + (-6 * s**2 + 6 * s) * p1 + (3 * s**2 - 2 * s) * v1) / h
    acc = ((12 * s - 6) * p0 + (6 * s - 4) * v0 + (6 - 12 * s) * p1 + (6 * s - 2) * v1) / h**2
    return val, der, acc


def playback(knot_time, c, cd, fn, fdn, stiffness, normal, mass, timestep, steps,
             k_free=5000.0, ee_mass=2.0) -> Reference:
    """The Reference of a plan given at its knots, one row per physics step, holding still after the plan.

    Position, velocity and feed-forward acceleration come from one cubic Hermite curve through
    the knots' (c, ċ), so that they are consistent (the knots' c̈ is not the curve's: the
    stiff controller would fight the difference); the force likewise from (n·f, n·ḟ).
    stiffness: K at each knot, NaN at free knots (they take the next contact stage's K); all NaN
    (a plan without a force model) keeps the free-motion gains throughout.
    k_free: the free-motion stiffness, critically damped for the end-effector's mass.
    """
    knot_time = np.asarray(knot_time, np.float64)
    t = np.arange(steps) * timestep                # row k drives the step from t_k = k·timestep
    end = t > knot_time[-1]
    tc = np.minimum(t, knot_time[-1])
    cr, cdr, cddr = hermite(tc, knot_time, np.asarray(c), np.asarray(cd))
    fr, _, _ = hermite(tc, knot_time, np.asarray(fn)[:, None], np.asarray(fdn)[:, None])
    cdr[end], cddr[end], fr[end] = 0.0, 0.0, 0.0
    b_free = 2 * np.sqrt(ee_mass * k_free)
    k_knot = np.asarray(stiffness, np.float64)
    contact = np.flatnonzero(~np.isnan(k_knot))
    if len(contact) == 0:                          # no stiffness in the plan (impact-agnostic): stay stiff
        k, b = np.full(steps, k_free), np.full(steps, b_free)
    else:
        k_knot = k_knot[contact[np.clip(np.searchsorted(contact, np.arange(len(k_knot))), 0, len(contact) - 1)]]
        k = k_knot[np.clip(np.searchsorted(knot_time, tc, side="right") - 1, 0, len(knot_time) - 1)]
        b = 2 * np.sqrt(mass * k)
    return _reference(cr, cdr, cddr, fr[:, 0], k, b, k_free, b_free, normal)


def compliance(c0, stiffness, mass, normal, steps) -> Reference:
    """Compliance-only: wait at c0 with no desired force and a constant K, critically damped for the object's mass."""
    c = np.tile(np.asarray(c0, np.float64), (steps, 1))
    z, k = np.zeros_like(c), np.full(steps, float(stiffness))
    b = 2 * np.sqrt(mass * k)
    return _reference(c, z, z, np.zeros(steps), k, b, stiffness, b[0], normal)


def _reference(c, cd, cdd, fn, k, b, k_free, b_free, normal) -> Reference:
    f32 = lambda a: np.asarray(a, np.float32)  # noqa: E731
    return Reference(f32(c), f32(cd), f32(cdd), f32(fn), f32(k), f32(b), f32(k_free), f32(b_free), f32(normal),
                     coast=np.zeros(len(normal), np.float32))


def stack(refs) -> Reference:
    """A batch of References (or ArmReferences) of one length (for vmap)."""
    return type(refs[0])(*(np.stack(x) for x in zip(*refs)))
