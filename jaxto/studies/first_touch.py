"""What the first touch of a pipeline rollout is made of: its velocity mismatch, its force, and their sources.

The first touch is the first physics step whose contact force (MuJoCo's contact solution, every
step) exceeds sims.controller.CONTACT_FORCE. Its velocity mismatch is the closing speed
v = u·(ẏ − ċ) of the object on the tip over the step before it (u: the direction of motion; v > 0:
closing), split exactly into

    v = u·(ẏ − ẏ_fit)      estimate: the true object against the fit of the plan in force, at the touch
      + u·(ẏ_fit − ċ_plan) plan: the plan's tip against the fitted object (its phantom's closing speed, and
                           the tip still turning to match when the object comes early)
      + u·(ċ_plan − ċ_ref) streaming: the 200 Hz samples and the cross-fade from the plan before
      + u·(ċ_ref − ċ)      tracking: the controller (the arm's impedance through Jᵀ; about 1 mm/s on the point)

with ċ_plan the plan's own tip velocity at the touch (its Hermite curve through the knots, on the
plan's clock, and past its contact time the "touch" playback's coast), ċ_ref the row of the streamed
reference the controller played. The first touch's force is the peak over TOUCH_WINDOW from the
touch; the contact stage's gains start at the latch, `latch_delay` after the touch (0 when latched on
the contact force at every step; the first 100 Hz reading over CONTACT_FORCE on the arm's sensor).
"""
from __future__ import annotations

import numpy as np

from sims import controller, estimation
from sims.controller import CONTACT_FORCE, hermite
from sims.stream import BLEND

TOUCH_WINDOW = 0.01    # s: the first touch's force is the peak over this long from the touch


def breakdown(out, b, u, timestep, playback="time", latch="force") -> dict | None:
    """The first touch of member b of a pipeline Outcome (jaxto.studies.pipeline), as a JSON-ready dict
    (SI units; None: no touch). u: (ν,) the direction of motion (−n); playback: the steppers'
    (sims.controller.PLAYBACKS; "touch": a tip past the plan's contact time coasts); latch: what latched
    contact, "force" (the contact force every step) or "sensor" (the arm's 100 Hz readings, `out.sensed`)."""
    tr, ref = out.trace, out.refs[b]
    f = np.nan_to_num(tr.force[b])
    hit = np.flatnonzero(f > CONTACT_FORCE)
    if not len(hit):
        return None
    k = int(hit[0])
    before = max(k - 1, 0)                      # rows are after each step: the state the touch started from
    t = float(out.time[before])
    y, yd, c, cd = (np.asarray(a[b, before], np.float64) for a in (tr.y, tr.yd, tr.c, tr.cd))
    w = int(round(TOUCH_WINDOW / timestep))
    closing = float(u @ (yd - cd))
    coast = playback == "touch"
    played = controller.row_at(np, ref, controller.start_clock(np, len(u)), k * timestep, timestep, coast=coast)
    cd_ref = np.asarray(played.cd, np.float64)   # the row that drove the touching step (nothing latched before it)
    result = {"time": float(out.time[k]), "closing_speed": closing, "force": float(f[k:k + w].max()),
              "planned_force": float(np.max(np.asarray(ref.fn[k:k + w], np.float64))),
              "tracking_speed": float(u @ (cd_ref - cd)),
              "tracking_position": float(u @ (np.asarray(played.c, np.float64) - c)),
              "coasting": bool(coast and controller.coasting(np, ref, controller.start_clock(np, len(u)), k * timestep, timestep))}
    taken = [(ts, p) for ts, p in out.plans[b] if ts <= t]
    fits = [(ts, e) for ts, e in (out.fits[b] if out.fits else []) if ts <= t]
    if taken and fits:
        start, plan = taken[-1]
        est = fits[-1][1]
        y_fit, yd_fit = (a[0] for a in estimation.predict(est, t))
        y_plan, yd_plan = (a[0] for a in estimation.predict(est, start))
        k0 = max(int(round(start / timestep)) - 1, 0)
        t_row = float(controller.contact_row(np, ref, timestep)) * timestep - start   # where the coast starts
        late = max(t - start - t_row, 0.0) if coast else 0.0
        _, cd_plan, _ = hermite(np.array([t - start - late]), plan.time, plan.traj["c"], plan.traj["cd"])   # (1, ν)
        guard = controller.GUARD * max(late - controller.GUARD_DELAY, 0.0) * np.asarray(ref.normal, np.float64)
        cd_plan = cd_plan[0] + late * np.asarray(ref.coast, np.float64) + guard
        result.update({
            "estimate_speed": float(u @ (yd - yd_fit)), "plan_speed": float(u @ (yd_fit - cd_plan)),
            "streaming_speed": float(u @ (cd_plan - cd_ref)),
            "estimate_position_at_touch": float(u @ (y - y_fit)),
            "estimate_position_at_replan": float(u @ (tr.y[b, k0] - y_plan)),
            "estimate_velocity_at_replan": float(u @ (tr.yd[b, k0] - yd_plan)),
            "last_plan_time": float(start), "planned_contact_time": float(start + plan.contact_start),
            "timing_error": float(out.time[k] - start - plan.contact_start),
            "since_take_over": float(t - start), "in_cross_fade": bool(len(taken) > 1 and t - start < BLEND),
            "plans_before": len(taken)})
    at = _latch_time(out, b, k) if latch == "sensor" else float(out.time[k])
    result["latch_delay"] = None if at is None else float(at - out.time[k])
    return result


def _latch_time(out, b, k):
    """When the sensor latched contact (s): its first reading over CONTACT_FORCE (None: none)."""
    if out.sensed is None or not len(out.sensed[b]):
        return None
    read = np.asarray(out.sensed[b])
    over = np.flatnonzero(read[:, 1] > CONTACT_FORCE)
    return float(read[over[0], 0]) if len(over) else None
