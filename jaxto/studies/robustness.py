"""Robustness to velocity-estimation error (`jaxto robustness`).

Plan for the scenario's (estimated) initial velocity ẏ_est, then simulate true velocities
ẏ_est (1 + ε) for the impact-aware plan and its baselines (jaxto.studies.baselines: the
impact-agnostic plan and compliance-only); success is jaxto.studies.criteria's.

Robust options for the impact-aware plan: ``robust="upper"`` plans for ẏ_est (1 + S);
``robust="select"`` plans candidates for ẏ_est (1 + e) over the spread (and the nominal and
upper plans), plays each on a separate, seeded selection sample and keeps the one with the
highest success rate (ties: the lowest worst-case peak force); ``robust="formulation"`` plans for
ẏ_est with the scenario's [robust] section set to the interval [1 − S, 1 + S] with scaled limits
(jaxto.problem.robust_approach: the plan time-scaled to any speed of the interval stays within a_max and f_max).
The playback (sims.controller PLAYBACKS) applies to both planned methods; compliance-only has no
plan to re-time.
"""
from __future__ import annotations

import numpy as np

from jaxto.planning.planner import Planner
from jaxto.problem import scenario
from jaxto.studies import baselines, rollouts, scenes
from jaxto.studies.baselines import COMPLIANCE_STIFFNESS, METHODS
from jaxto.studies.criteria import FORCE_FACTOR, epsilons, outcome, summarise
from sims import controller

SELECTION_SEED = 7919          # the selection sample never reuses the evaluation sample
ROBUST = ("none", "upper", "select", "formulation")


def robust_planner(source, robot="point"):
    """The scenario with a [robust] section over a velocity interval with scaled limits (its other
    [robust] keys kept): (planner, params), planned for `robot` (jaxto.studies.scenes.limited); the
    interval is a parameter, set per spread."""
    raw = scenario.read(source)
    raw["robust"] = {**raw.get("robust", {}), "velocity_interval": [1.0, 1.0], "scaled_limits": True}
    try:
        structure, params = scenario.parse(raw)
    except scenario.ScenarioError as e:
        raise scenario.ScenarioError(f"{source}: {e}") from None
    structure, params = scenes.limited(structure, params, robot)
    return Planner(structure, params), params


def with_speed(params, factor):
    """The task with its initial object velocity scaled by `factor`."""
    return scenario.set_path(params, "initial.velocity", np.asarray(params["initial"]["velocity"]) * factor)




class Study:
    """The plans of one scenario (nominal, agnostic, robust candidates), played over ε samples."""

    def __init__(self, source="halt", engine="c", playback="time", robust="none", candidates=5, hold=0.5,
                 chunk=256, devices=None, bar=True, log=lambda msg: None, planned=None, robot="point"):
        """planned: (planner, params, agnostic plan) already built for `source` (skips planning them).
        robot: a sims.robots name, "point" (alias "floating": the end-effector on slides) or "arm" (the 7-joint
        arm); engine, chunk, devices, bar: the rollouts' (jaxto.studies.rollouts.Rollouts)."""
        if playback not in controller.PLAYBACKS:
            raise scenario.ScenarioError(f"--playback: one of {controller.PLAYBACKS} (got {playback!r})")
        if robust not in ROBUST:
            raise scenario.ScenarioError(f"--robust: one of {ROBUST} (got {robust!r})")
        rollouts.mesh(engine, devices)                      # bad --engine / --devices before planning
        if planned is None:
            agnostic, _ = baselines.agnostic_plan(source)
            structure, params = scenes.task(source, robot)
            planned = (Planner(structure, params), params, agnostic)
        self.planner, self.params, self.agnostic = planned
        self.playback, self.robust, self.candidates, self.hold, self.log = playback, robust, candidates, hold, log
        self._plans = {}
        self._robust = robust_planner(source, robot) if robust == "formulation" else None
        nominal = self.plan(0.0)
        log(f"planned: aware {nominal.status}, agnostic {self.agnostic.status}")
        self.rollouts = rollouts.Rollouts(scenes.scene(self.params, robot), engine, chunk, devices, bar)

    def plan(self, e):
        """The impact-aware plan for ẏ_est (1 + e), solved once."""
        key = round(float(e), 6)
        if key not in self._plans:
            self._plans[key] = self.planner.solve(with_speed(self.params, 1.0 + key))
        return self._plans[key]

    def robust_plan(self, spread):
        """The plan of the robust formulation over the speed interval [1 − spread, 1 + spread], solved once."""
        key = ("formulation", round(float(spread), 6))
        if key not in self._plans:
            planner, params = self._robust
            self._plans[key] = planner.solve(scenario.set_path(params, "robust.velocity_interval",
                                                               np.array([1.0 - key[1], 1.0 + key[1]])))
        return self._plans[key]

    def candidate_plans(self, spread) -> dict:
        es = {0.0, spread}
        if self.robust == "select":
            es |= set(np.round(np.linspace(-spread, spread, self.candidates), 6).tolist())
        plans = {e: self.plan(e) for e in sorted(es)}
        return {e: p for e, p in plans.items() if p.status == "converged" or e == 0.0}

    def references(self, plans, steps):
        return [scenes.reference(p, self.rollouts.scene, steps) for p in plans]

    def steps(self, plans, spread):
        """Physics steps: the longest plan stretched for the slowest object, then `hold` seconds."""
        end = max(p.time[-1] for p in plans) / (1.0 - spread)
        return int(np.ceil((end + self.hold) / self.rollouts.scene.timestep))

    def play(self, plans, eps, steps, playback, desc):
        """Outcomes of every plan at every ε: dict name → per-rollout metrics (plan-major order)."""
        refs = self.references(plans, steps)
        which = np.repeat(np.arange(len(plans)), len(eps))
        m = self.evaluate(refs, which, np.tile(1.0 + eps, len(plans)), playback, desc)
        return [{k: v[i * len(eps):(i + 1) * len(eps)] for k, v in m.items()} for i in range(len(plans))]

    def evaluate(self, refs, which, scales, playback, desc) -> dict:
        """Metrics of rollouts: refs[which[j]] played with the object's velocity × scales[j]."""
        states = scenes.initial_states(self.rollouts.scene, [(self.params, s) for s in scales])
        return self.rollouts.evaluate(refs, which, *states, scenes.workspace(self.params), playback, desc)

    def choose(self, spread, samples, steps):
        """The robust option's plan and its selection record (None for robust='none')."""
        if self.robust == "none":
            return self.plan(0.0), None
        if self.robust == "upper":
            return self.plan(spread), {"planned_for": spread}
        if self.robust == "formulation":
            return self.robust_plan(spread), {"planned_for": 0.0, "velocity_interval": [1.0 - spread, 1.0 + spread]}
        cands = self.candidate_plans(spread)
        sel = epsilons(samples, spread, SELECTION_SEED)
        outs = self.play(list(cands.values()), sel, steps, self.playback, "selection")
        scores = {e: (float(np.mean(outcome(o, FORCE_FACTOR * p.peak_force)["success"])), -float(o["peak_force"].max()))
                  for (e, p), o in zip(cands.items(), outs)}
        best = max(scores, key=scores.get)
        return cands[best], {"planned_for": best, "candidates": {f"{e:+.4f}": s[0] for e, s in scores.items()}}

    def run(self, samples, spread, seed=None) -> tuple[dict, dict]:
        """(summary, per-rollout rows) at one spread; the summary follows the JSON contract."""
        nominal = self.plan(0.0)
        eps = epsilons(samples, spread, seed)
        extra = ([] if self.robust == "none" else [self.robust_plan(spread)] if self.robust == "formulation"
                 else [self.plan(spread)])
        steps = self.steps([nominal, self.agnostic, *extra], spread)
        aware, selection = self.choose(spread, samples, steps)
        r0, s0 = self.rollouts.played, self.rollouts.seconds
        plans = [aware, self.agnostic] + ([nominal] if aware is not nominal else [])
        outs = self.play(plans, eps, steps, self.playback, f"±{spread:.0%}")
        comp = scenes.compliance(self.rollouts.scene, self.params, COMPLIANCE_STIFFNESS, steps)
        outs.insert(2, self.evaluate([comp], np.zeros(len(eps), int), 1.0 + eps, "time", "compliance"))
        limits = [FORCE_FACTOR * aware.peak_force, FORCE_FACTOR * self.agnostic.peak_force,
                  FORCE_FACTOR * nominal.peak_force, FORCE_FACTOR * nominal.peak_force]
        res = [outcome(o, lim) for o, lim in zip(outs, limits)]
        rate = (self.rollouts.played - r0) / max(self.rollouts.seconds - s0, 1e-9)
        out = {"samples": int(samples), "spread": float(spread), "engine": self.rollouts.engine,
               "robot": self.rollouts.scene.robot, "playback": self.playback, "robust": self.robust,
               "rollouts_per_second": rate, "devices": self.rollouts.devices}
        names = list(METHODS) + (["nominal_aware"] if len(res) == 4 else [])
        for name, o in zip(names, res):
            out[name] = summarise(o)
        for name, p in (("aware", aware), ("agnostic", self.agnostic), ("nominal_aware", nominal)):
            if name in out:
                out[name].update(planned_peak_force=p.peak_force, objective=float(p.objective),
                                 contact_duration=p.contact_duration, plan_status=p.status,
                                 alpha={str(k): v for k, v in p.alpha.items()},
                                 max_acceleration=float(np.max(np.abs(p.traj["cdd"]))))
        if selection is not None:
            out["selection"] = selection
            out["robust_gain"] = out["aware"]["success_rate"] - out.get("nominal_aware", out["aware"])["success_rate"]
        rows = {"epsilon": eps, **{name: o for name, o in zip(names, res)}}
        return out, rows
