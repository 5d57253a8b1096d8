"""The experiment's pipeline with optional closed-loop re-planning (MPC), for a batch of rollouts.

Times run from the moment the object enters the tracking window:
- [0, WINDOW): the tip holds still at c0; the object is tracked at 100 Hz with noise σ;
- at WINDOW: fit y0, ẏ0, μ_r (sims.estimation), predict the object's state at
  t_plan = WINDOW + BUDGET (the planner's time budget: the paper's 150 ms), plan from it (Planning:
  the osqp Planner or the jitted JitPlanner) and stream the plan from t_plan at 200 Hz (sims.stream);
- re-planning at HZ: at each tick t before contact, fit all samples so far, predict the state at
  the next tick t⁺ and plan from it with the end-effector starting at the current command's
  position and velocity at t⁺ (so the command stays continuous), warm-started from the previous
  plan; from t⁺ the new plan takes over (a BLEND-long cross-fade). A plan that did not converge is
  dropped (the previous one plays on). Re-planning stops at the first measured contact, or once
  the current plan's contact is less than COMMIT after t⁺.

Members: "aware" with a velocity-estimation error ε (the first plan is for ẏ_fit / (1 + ε), so the
true speed is the planned one × (1 + ε), as in jaxto.robustness; re-estimates carry only their own
noise) and "compliance" (K = COMPLIANCE_STIFFNESS at c0 throughout, critically damped). With the
osqp Planner (the default, fast on CPU) each tick plans only the members that re-plan; with the
jitted JitPlanner (qp="jax") one vmapped call per tick serves every aware member (those not
re-planning then pass their last task and solution, which converge at once), so one batch shape
compiles once.
"""
from __future__ import annotations

import copy
import sys
import time
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from sims import controller, estimation, stream
from sims.rollout import Trace
from solvers.result import STATUSES, Result

from . import scenario, simulate
from .jit_planner import JitPlanner
from .planner import Planner, to_plan
from .robustness import COMPLIANCE_STIFFNESS

WINDOW, BUDGET, COMMIT = 0.2, 0.15, 0.05     # s
MAX_ITERATIONS = 30                          # SQP iterations (a jitted batch waits for its slowest member)
QPS = ("osqp", "jax")
MIN_SPEED = 0.05                             # m/s: no plan for an object (predicted) this slow
MU_MAX = 0.01      # the fitted μ_r is clipped to [0, MU_MAX] for planning: with μ_r = 0.02 the SQP did not
                   # converge on `halt` at 0.59 m/s (nor from a frictionless warm start) -- a prior on the cart


class Member(NamedTuple):
    kind: str = "aware"        # or "compliance"
    epsilon: float = 0.0       # velocity-estimation error of the first plan
    replan: bool = False


class Planning:
    """Plan a list of tasks from the default guess or from given x: one jitted, vmapped JitPlanner call
    (qp="jax": for GPU / vmap) or the osqp Planner task by task (qp="osqp": the fast one on CPU)."""

    def __init__(self, structure, params, qp="osqp", planner=None):
        """planner: an osqp Planner of this structure (with friction) to share (its compiled NLP), run at
        MAX_ITERATIONS here."""
        if qp not in QPS:
            raise ValueError(f"qp: one of {QPS} (got {qp!r})")
        structure = scenario.with_friction(structure)       # the fitted μ_r is planned for
        self.structure, self.qp = structure, qp
        self.batched = qp == "jax"
        if planner is not None and (qp != "osqp" or planner.qp != "osqp" or planner.structure != structure):
            raise ValueError("planner: an osqp Planner of the same structure, for qp='osqp'")
        if qp == "osqp":
            self.planner = copy.copy(planner) if planner else Planner(structure, params)
            self.planner.options = {**self.planner.options, "max_iterations": MAX_ITERATIONS}
            return
        self.jp = JitPlanner(structure, params, {"max_iterations": MAX_ITERATIONS})
        tr = self.jp.tr

        def one(p, x0, fresh):
            return self.jp.solve(p, jnp.where(fresh, tr.initial_guess(p), x0))

        self._solve = jax.jit(jax.vmap(one))

    def solve(self, tasks, x0s, fresh):
        """(Plans, seconds of the call); fresh[i]: start task i from the default guess."""
        if not self.batched:
            t0 = time.perf_counter()
            plans = [self._one(p, None if f else x) for p, x, f in zip(tasks, x0s, fresh)]
            return plans, time.perf_counter() - t0
        stacked = jax.tree.map(lambda *a: jnp.stack(a), *tasks)
        x = jnp.stack([jnp.zeros(self.jp.tr.n) if x is None else jnp.asarray(x) for x in x0s])
        t0 = time.perf_counter()
        sol = jax.block_until_ready(self._solve(stacked, x, jnp.asarray(fresh)))
        seconds = time.perf_counter() - t0
        plans = []
        for i, p in enumerate(tasks):
            res = Result(x=np.asarray(sol.x[i]), objective=float(sol.objective[i]), status=STATUSES[int(sol.status[i])],
                         iterations=int(sol.iterations[i]), constraint_violation=float(sol.constraint_violation[i]),
                         kkt_residual=float(sol.kkt_residual[i]), multipliers={})
            plans.append(to_plan(self.structure, self.jp.tr, res, p))
        return plans, seconds


    def _one(self, p, x0):
        """One osqp plan; from the default guess with μ_r > 0 by continuation in μ_r: the frictionless task
        first, then the task warm-started from it (the default guess ignores friction, and from it the SQP
        stalled at μ_r = 0.01, 0.62 m/s on `halt`, where the warm start converges in 6 iterations)."""
        if x0 is not None or float(p["object"]["rolling_friction"]) == 0.0:
            return self.planner.solve(p, x0)
        base = self.planner.solve(scenario.set_path(p, "object.rolling_friction", 0.0))
        return self.planner.solve(p, base.x if base.status == "converged" else None)


def task(params, y, yd, c, cd, friction):
    """The planning task from a predicted object state and the end-effector's (commanded) state."""
    for key, v in (("initial.position", y), ("initial.velocity", yd), ("initial.ee_position", c),
                   ("initial.ee_velocity", cd), ("object.rolling_friction", float(np.clip(friction, 0.0, MU_MAX)))):
        params = scenario.set_path(params, key, np.asarray(v, np.float64))
    return params


class Outcome(NamedTuple):
    trace: Trace                 # (B, T, ...)
    time: np.ndarray             # (T,) time of each row
    samples: list                # per member: (times, noisy positions) tracked
    estimates: list              # per member: the first Estimate (None for compliance)
    plans: list                  # per member: [(t_start, Plan)] in the order they took over
    latency: list                # per planning call: (fit seconds, solve seconds, members planned)
    attempts: list               # per plan computed: (member, time it would take over, status, SQP iterations)
    refs: list                   # per member: the final Reference
    sensed: list = None          # per member: the tool's force sensor readings (time, n·f), if the robot has one


class Pipeline:
    """Track → estimate → plan → stream (→ re-plan) for a batch of members, on a stepper (sims.stepping)."""

    def __init__(self, planning: Planning, params, scene, make_stepper, duration=3.0):
        """make_stepper(scene, qpos0, qvel0, segment): a stepper (sims.stepping interface)."""
        self.planning, self.params, self.scene, self.make_stepper = planning, params, scene, make_stepper
        dt = scene.timestep
        self.segment = int(round(1.0 / (estimation.SENSING_RATE * dt)))   # physics steps per sample
        self.steps = int(np.ceil(duration / dt / self.segment)) * self.segment
        v = np.asarray(params["initial"]["velocity"])
        self.u = v / np.linalg.norm(v)               # direction of motion (−n)
        self.c0 = np.asarray(params["initial"]["ee_position"])

    def start_state(self, speed):
        """(qpos, qvel): the object entering the window, placed to reach the scenario's position at t_plan."""
        y0 = np.asarray(self.params["initial"]["position"]) - speed * (WINDOW + BUDGET) * self.u
        return self.scene.initial_state(y0, speed * self.u, self.c0, -self.u)

    def run(self, members, speed, noise=estimation.NOISE, replan_hz=0.0, seed=0, log=lambda m: None,
            bar=False) -> Outcome:
        """Roll out the members; bar: a tqdm progress bar over the simulated time."""
        sc, dt, seg, T = self.scene, self.scene.timestep, self.segment, self.steps
        B, n, mass = len(members), -self.u, sc.object_mass
        q0, v0 = self.start_state(speed)
        stepper = self.make_stepper(sc, np.tile(q0, (B, 1)), np.tile(v0, (B, 1)), seg)
        hold = sc.adapt(stream.hold(self.c0, n, mass, dt, T, ee_mass=sc.ee_mass))     # adapt: the arm's joint rows
        comp = sc.adapt(controller.compliance(self.c0, COMPLIANCE_STIFFNESS, mass, n, T))
        refs = [comp if m.kind == "compliance" else hold for m in members]
        aware = [b for b, m in enumerate(members) if m.kind == "aware"]
        rngs = [np.random.default_rng([seed, b]) for b in range(B)]
        samples = [([], []) for _ in range(B)]
        estimates, plans, latency, attempts = [None] * B, [[] for _ in range(B)], [], []
        tasks, contact_at = {}, {b: np.inf for b in aware}
        replanning = {b for b in aware if members[b].replan and replan_hz > 0}
        k_window, k_plan = int(round(WINDOW / dt)), int(round((WINDOW + BUDGET) / dt))
        period = seg * max(1, int(round(estimation.SENSING_RATE / replan_hz))) if replan_hz > 0 else 0
        parts, k = [], 0

        def plan_for(who, k_switch, first):
            """Fit, predict the state at k_switch, plan all aware members (who: those that act on theirs)."""
            t_switch, fit_s = k_switch * dt, 0.0
            fresh = {}
            for b in who:
                t0 = time.perf_counter()
                est = estimation.fit(*samples[b])
                fit_s += time.perf_counter() - t0
                y, yd = (a[0] for a in estimation.predict(est, t_switch))
                if first:
                    estimates[b] = est
                    yd = yd / (1.0 + members[b].epsilon)
                if np.linalg.norm(yd) < MIN_SPEED:
                    continue
                c, cd = (np.asarray(refs[b].c[k_switch], np.float64), np.asarray(refs[b].cd[k_switch], np.float64))
                tasks[b], fresh[b] = task(self.params, y, yd, c, cd, est.friction), first
            acting = [b for b in who if b in fresh]
            if not acting:
                return
            order = [b for b in aware if b in tasks] if self.planning.batched else acting
            got, solve_s = self.planning.solve([tasks[b] for b in order],
                                               [plans[b][-1][1].x if plans[b] else None for b in order],
                                               [fresh.get(b, not plans[b]) for b in order])
            latency.append((fit_s, solve_s, len(acting)))
            for b, p in zip(order, got):
                if b in acting:
                    attempts.append((b, t_switch, p.status, p.iterations))
                if b in acting and (p.status == "converged" or first):
                    new = stream.stream(simulate.reference(p, sc, T, start=t_switch), dt)
                    refs[b] = stream.splice(refs[b], new, k_switch, dt)
                    plans[b].append((t_switch, p))
                    contact_at[b] = t_switch + p.contact_start

        progress = tqdm(total=T, unit="step", desc="rollouts", disable=not bar, file=sys.stderr)
        while k < T:
            if k == k_window and aware:
                plan_for(aware, k_plan, True)
                log(f"planned at t = {k_plan * dt:.3f} s: " + ", ".join(plans[b][-1][1].status for b in aware if plans[b]))
            elif period and k >= k_plan and (k - k_plan) % period == 0 and k + period < T:
                latched = stepper.latched
                for b in list(replanning):
                    if latched[b] or contact_at[b] - (k + period) * dt < COMMIT or not plans[b]:
                        replanning.discard(b)
                if replanning:
                    plan_for(sorted(replanning), k + period, False)
            part = stepper.advance(refs, seg)
            parts.append(part)
            k += seg
            progress.update(seg)
            for b in range(B):
                samples[b][0].append(k * dt)
                samples[b][1].append(part.y[b, -1] + noise * rngs[b].standard_normal(sc.dim))
        progress.close()
        trace = Trace(*(np.concatenate([p[i] for p in parts], axis=1) for i in range(5)))
        samples = [(np.asarray(t), np.asarray(y)) for t, y in samples]
        sensed = [np.asarray(r).reshape(-1, 2) for r in stepper.sensed] if hasattr(stepper, "sensed") else None
        return Outcome(trace, (np.arange(T) + 1) * dt, samples, estimates, plans, latency, attempts, refs, sensed)
