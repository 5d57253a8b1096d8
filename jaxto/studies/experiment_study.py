"""Open loop against closed-loop re-planning under velocity-estimation error (`jaxto experiment --spread`).

For each ε on a grid over ±S, two members run the experiment pipeline in one batch: the open-loop
plan (planned once for ẏ_fit / (1 + ε), played on its own clock) and a member that plans for the
same estimate and re-plans at HZ during the approach, every fit with the calibration throw's prior on μ_r (its plans made for jaxto.studies.pipeline's phantom
object, within its acceleration reserve). Success is jaxto.studies.criteria's, against the planned peak of
the plan in force at contact; `within_bound_rate` is the share halted, contact kept, with the peak within
BOUND × that planned peak. Per member the first touch (jaxto.studies.first_touch): its closing speed and
force, summarised by percentiles. The summary also counts the re-plans by SQP status (a re-plan that did
not converge is dropped).
"""
from __future__ import annotations

import numpy as np

from jaxto.studies import first_touch
from jaxto.studies.criteria import FORCE_FACTOR, epsilons, outcome, percentiles
from jaxto.studies.pipeline import LATCH, PLAYBACK, Member
from sims import estimation

BOUND = 1.5      # `within_bound_rate`: the measured peak within 50 % of the planned peak


def compare(experiment, speed, spread, samples, replan, noise=estimation.NOISE, seed=0, engine="c", log=lambda m: None):
    """(summary, rows) at one spread: success rates and peak forces of open loop and re-planning."""
    eps = epsilons(samples, spread)
    members = [Member("aware", float(e), False) for e in eps] + [Member("aware", float(e), True) for e in eps]
    prior = experiment.prior(speed, noise, seed, engine)
    out = experiment.pipeline(engine).run(members, speed, noise, replan, seed, log, bar=True, prior=prior)
    m = experiment.evaluate(out)
    planned = np.array([p[-1][1].peak_force if p else np.nan for p in out.plans])
    success = outcome(m, FORCE_FACTOR * planned)["success"]
    within = m["halted"] & ~m["contact_lost"] & ~m["diverged"] & (m["peak_force"] <= BOUND * planned)
    pipe = experiment.pipeline(engine)
    touches = [first_touch.breakdown(out, b, pipe.u, pipe.scene.timestep, PLAYBACK, LATCH) for b in range(len(members))]
    n = len(eps)
    summary = {"speed": float(speed), "spread": float(spread), "samples": int(samples), "replan_hz": float(replan),
               "noise": float(noise), "engine": engine,
               "friction_prior": prior and prior._asdict()}
    rows = {"epsilon": eps}
    for name, sl in (("open_loop", slice(0, n)), ("replan", slice(n, 2 * n))):
        touch = [t for t in touches[sl] if t is not None]
        summary[name] = {"success_rate": float(np.mean(success[sl])), "within_bound_rate": float(np.mean(within[sl])),
                         "peak_ratio": percentiles(m["peak_force"][sl] / planned[sl]),
                         "first_touch_closing_speed": percentiles([t["closing_speed"] for t in touch]) if touch else None,
                         "first_touch_force": percentiles([t["force"] for t in touch]) if touch else None,
                         "contact_lost_rate": float(np.mean(m["contact_lost"][sl])),
                         "halted_rate": float(np.mean(m["halted"][sl])), "peak_force": percentiles(m["peak_force"][sl]),
                         "plans": float(np.mean([len(p) for p in out.plans[sl]]))}
        rows[name] = {"success": success[sl], "peak_force": m["peak_force"][sl], "contact_lost": m["contact_lost"][sl],
                      "halted": m["halted"][sl], "planned_peak_force": planned[sl],
                      "first_touch_closing_speed": np.array([np.nan if t is None else t["closing_speed"] for t in touches[sl]]),
                      "first_touch_force": np.array([np.nan if t is None else t["force"] for t in touches[sl]])}
    replans = [(st, it) for b, t, st, it in out.attempts if b >= n and t > min(t for _, t, _, _ in out.attempts)]
    statuses = [st for st, _ in replans]
    summary["replans"] = {"count": len(replans), **{s_: statuses.count(s_) for s_ in sorted(set(statuses))},
                          "iterations": percentiles([it for _, it in replans]) if replans else None}
    summary["first_plans"] = {s_: [st for b, t, st, _ in out.attempts if b < n].count(s_)
                              for s_ in sorted({st for b, _, st, _ in out.attempts if b < n})}
    ticks = [1e3 * (a + b) / max(m_, 1) for a, b, m_ in out.latency[1:]]
    summary["replan_ms_per_member"] = percentiles(ticks) if ticks else None
    return summary, rows
