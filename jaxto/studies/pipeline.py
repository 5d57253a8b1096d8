"""The experiment's pipeline with optional closed-loop re-planning (MPC), for a batch of rollouts.

Times run from the moment the object enters the tracking window:
- [0, WINDOW): the tip holds still at c0; the object is tracked at 100 Hz with noise σ;
- at WINDOW: fit y0, ẏ0, μ_r (sims.estimation), predict the object's state at
  t_plan = WINDOW + BUDGET (the planner's time budget: the paper's 150 ms), plan from it (Planning:
  the osqp Planner or the jitted JitPlanner) and stream the plan from t_plan at 200 Hz (sims.stream);
- every reference is played as sims.controller's "touch" playback (PLAYBACK: a tip past the plan's
  contact time coasts until the touch, and the contact stage starts on it), contact latched on the
  contact force at every physics step (LATCH);
- re-planning at HZ: at each tick t before contact, fit all samples so far, predict the state at
  the next tick t⁺ and plan from it with the end-effector starting at the current command's
  position and velocity at t⁺ (so the command stays continuous), from the new task's default guess
  (jaxto.problem.guess: consistent with that state; the previous plan, made for an earlier state and
  estimate, was a poor start: from it the SQP mostly ended at the iteration cap); from t⁺ the new
  plan takes over (sims.stream.splice: its tip curve at once, what it starts off from the command faded out
  over BLEND, its forces and gains cross-faded; the arm's joint rows then by IK of the spliced curve, so that
  they stay that curve's). A plan that did not converge is dropped (the previous
  one plays on). Re-planning stops at the first measured contact, or once the current plan's
  contact is less than COMMIT after t⁺.

A member that re-plans makes every plan, its first included, for a phantom object slightly ahead,
slower and lighter (`closed_loop_task`), within RESERVE of the acceleration limit (a plan that does not
converge so is retried at the full limit), with ΔT ≥ MIN_STEP; an open-loop member plans the task
as estimated.

Members: "aware" with a velocity-estimation error ε (the first plan is for ẏ_fit / (1 + ε), so the
true speed is the planned one × (1 + ε), as in jaxto.studies.robustness; re-estimates carry only their own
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

import sims.engines
from jaxto.planning.jit_planner import JitPlanner
from jaxto.planning.planner import Planner, to_plan
from jaxto.problem import scenario
from jaxto.problem.phases import CONTACT
from jaxto.studies import scenes
from jaxto.studies.baselines import COMPLIANCE_STIFFNESS
from sims import controller, estimation, stream
from sims.trace import Trace
from solvers.result import STATUSES, Result

WINDOW, BUDGET = 0.2, 0.15                   # s
MIN_STEP = 0.002   # s: the tasks' least ΔT (the scenario's 5 ms would keep a late re-plan's free phase ≥ 50 ms,
                   # so the last re-plan would predict the object ≥ 0.1 s ahead, where the fit is less accurate)
COMMIT = 0.02      # s: no re-plan whose plan in force makes contact sooner than this after t⁺ (10 free knots × MIN_STEP)
RESERVE = 0.85     # plans use this share of robot.max_acceleration: the planned approach ends turning at the limit,
                   # where a re-plan that finds the object ahead of the previous plan is infeasible; with the reserve
                   # (used by the retry at the full limit) the late re-plans can still correct it
MAX_ITERATIONS = 30                          # SQP iterations (a jitted batch waits for its slowest member)
QPS = ("osqp", "jax")
MIN_SPEED = 0.05                             # m/s: no plan for an object (predicted) this slow
WORKSPACE_RESERVE = 5e-3  # m: the far end of the workspace along the motion is this much nearer in a re-planning member's
                          # tasks: its object arrives late and faster than the phantom, and pushed the tip up to 11 mm
                          # beyond the planned halt (1 mm beyond the 1 cm tolerance of `halted`)
CONTACT_MARGIN = 1e-3     # m and m/s: a re-planning member plans for a phantom of the object, CLOSING_SPEED slower and
CLOSING_SPEED = 0.004     # so far ahead that at the planned contact the real object is a margin behind the tip,
                          # closing at CLOSING_SPEED (`closed_loop_task`); the margin is MARGIN_Z standard deviations
MARGIN_Z = 2.0            # of the fit's position at the expected contact (sims.estimation.motion_sd), within
MIN_MARGIN = 3e-4         # [MIN_MARGIN, CONTACT_MARGIN]: the object must not come early, and the later it comes the
                          # longer the tip coasts
PLAYBACK = "touch"        # sims.controller: the contact stage starts on the measured first touch, the tip coasting till then
LATCH = "force"           # contact latched on the contact force at every physics step (not a 100 Hz sensor)
SHORTFALL = 0.03          # the phantom is this much lighter: the planned impulse falls short of the object's momentum
MU_MAX = 0.01      # the fitted μ_r is clipped to [0, MU_MAX] for planning (a prior on the cart): from the
                   # default guess the first plans of the ±20/30 % study converged 16/16 at μ_r = 0.01, 10/16 at 0.02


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
        self._warm = None                                   # the warm-up's hot start (osqp)
        if planner is not None and (qp != "osqp" or planner.qp != "osqp" or planner.structure != structure):
            raise ValueError("planner: an osqp Planner of the same structure, for qp='osqp'")
        if qp == "osqp":
            self.planner = copy.copy(planner) if planner else Planner(structure, params)
            self.planner.options = {**self.planner.options, "max_iterations": MAX_ITERATIONS}
            tr = self.planner.tr
        else:
            self.jp = JitPlanner(structure, params, {"max_iterations": MAX_ITERATIONS})
            tr = self.jp.tr

            def one(p, x0, fresh):
                return self.jp.solve(p, jnp.where(fresh, tr.initial_guess(p), x0))

            self._solve = jax.jit(jax.vmap(one))
        before = structure.segment_phase[: int(np.argmax(structure.knot_mode == CONTACT))]
        self._contact_time = jax.jit(lambda q: jnp.sum(tr.unpack(tr.initial_guess(q))["dt"][before]))

    def warm_up(self, params, batch=1):
        """Compile on `batch` copies of the task params; every later `restart` goes back to the hot start
        this solve leaves (osqp; the jax back-end has none)."""
        self.solve([params] * batch, [None] * batch, [True] * batch)
        self._warm = None if self.batched else self.planner.hot

    def restart(self):
        """Back to the warm-up's hot start (no-op before `warm_up`): a run's first plan then does not
        depend on the run before it (a hot start from the last re-plan near contact is a poor one for
        a run's first plan)."""
        if self._warm is not None:
            self.planner.hot = self._warm

    def guess_contact_time(self, params):
        """When the default guess of a task makes contact (s): the first plan's expected time to contact."""
        return float(self._contact_time(params))

    def solve(self, tasks, x0s, fresh):
        """(Plans, seconds of the call); fresh[i]: start task i from the default guess."""
        if not self.batched:
            t0 = time.perf_counter()
            plans = [self.planner.solve(p, None if f else x) for p, x, f in zip(tasks, x0s, fresh)]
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


def task(params, y, yd, c, cd, friction):
    """The planning task from a predicted object state and the end-effector's (commanded) state."""
    for key, v in (("initial.position", y), ("initial.velocity", yd), ("initial.ee_position", c),
                   ("initial.ee_velocity", cd), ("object.rolling_friction", float(np.clip(friction, 0.0, MU_MAX)))):
        params = scenario.set_path(params, key, np.asarray(v, np.float64))
    return params


def closed_loop_task(params, y, yd, c, cd, friction, lead_time, margin=CONTACT_MARGIN, acceleration=RESERVE):
    """The task of a member that re-plans: `task` for a phantom of the object, within `acceleration` ×
    the scenario's acceleration limit and WORKSPACE_RESERVE short of the workspace's far end, with
    ΔT ≥ MIN_STEP.

    The phantom is CLOSING_SPEED slower than the object and margin + CLOSING_SPEED ·
    lead_time ahead of it (lead_time: the expected time to contact), so that the real object meets
    the tip after the planned contact, closing at about CLOSING_SPEED. Why: the planned approach
    ends with the tip turning at up to a_max to match the object's speed at the contact instant, so
    an object early by e meets it at about sqrt(2 a_max e) (on `halt` at 0.63 m/s, C engine, known
    offsets: 0.5 mm early, 135 N against 14 N planned), while one that is late meets a tip that
    coasts at the phantom's speed until the touch (the PLAYBACK), so that it touches at about
    CLOSING_SPEED plus the estimate's own speed error (about 1,700 N per m/s on the point's first
    touch: docs/experiment.md, "The first touch"). The phantom is also SHORTFALL
    lighter, so that the object keeps a little momentum at the end of the plan and rests against the
    tip, which then holds still without a force offset: a late object was otherwise halted a few ms
    early, pushed back and drifted 1.1 mm off the tip (contact lost, not halted).
    """
    yd = np.asarray(yd, np.float64)
    speed = float(np.linalg.norm(yd))
    u = yd / max(speed, MIN_SPEED)
    y = np.asarray(y, np.float64) + (margin + CLOSING_SPEED * lead_time) * u
    params = task(params, y, yd - min(CLOSING_SPEED, speed / 2) * u, c, cd, friction)
    rob, dt = params["robot"], params["timing"]["dt"]
    for key, v in (("object.mass", (1.0 - SHORTFALL) * float(params["object"]["mass"])),
                   ("robot.max_acceleration", acceleration * float(rob["max_acceleration"])),
                   ("robot.workspace_hi", np.asarray(rob["workspace_hi"]) - WORKSPACE_RESERVE * np.maximum(u, 0.0)),
                   ("robot.workspace_lo", np.asarray(rob["workspace_lo"]) - WORKSPACE_RESERVE * np.minimum(u, 0.0)),
                   ("timing.dt", [min(MIN_STEP, float(dt[0])), float(dt[1])])):
        params = scenario.set_path(params, key, np.asarray(v, np.float64))
    return params


def matchable(params):
    """Whether the tip can still match the object's speed before the gap between them closes, within the
    task's acceleration limit (1-D along the motion, bang-bang): planning a task that fails this check
    only costs SQP iterations towards `infeasible`."""
    ini = params["initial"]
    yd = np.asarray(ini["velocity"])
    u = yd / np.linalg.norm(yd)
    gap = (np.asarray(ini["ee_position"]) - np.asarray(ini["position"])) @ u - float(params["object"]["half_size"])
    closing = (yd - np.asarray(ini["ee_velocity"])) @ u
    return closing <= 0 or (gap > 0 and closing**2 / (2 * gap) <= float(params["robot"]["max_acceleration"]))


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
    fits: list = None            # per member: [(t_start, Estimate)] of each plan in `plans`, the fit it was planned from
    qpos: np.ndarray = None      # (B, T, nq) the joint positions after each step, where the stepper records them (the arm's C engine)


class Pipeline:
    """Track → estimate → plan → stream (→ re-plan) for a batch of members, on the scene's stepper (sims.engines.stepper)."""

    def __init__(self, planning: Planning, params, scene, engine, duration=3.0):
        """engine: one of the scene's engines (sims.engines), that advances the members' rollouts sample by sample;
        duration: the simulated time [s]."""
        self.planning, self.params, self.scene, self.engine = planning, params, scene, engine
        dt = scene.timestep
        self.segment = int(round(1.0 / (estimation.SENSING_RATE * dt)))   # physics steps per sample
        self.steps = int(np.ceil(duration / dt / self.segment)) * self.segment
        v = np.asarray(params["initial"]["velocity"])
        self.u = v / np.linalg.norm(v)               # direction of motion (−n)
        self.c0 = np.asarray(params["initial"]["ee_position"])

    def entry(self, speed):
        """(ν,) where the object enters the window, to reach the scenario's position at t_plan at `speed`."""
        return np.asarray(self.params["initial"]["position"]) - speed * (WINDOW + BUDGET) * self.u

    def start_state(self, speed):
        """(qpos, qvel): the object entering the window (`entry`), the tip at rest at its start."""
        return self.scene.initial_state(self.entry(speed), speed * self.u, self.c0, -self.u)

    def run(self, members, speed, noise=estimation.NOISE, replan_hz=0.0, seed=0, log=lambda m: None,
            bar=False, prior=None) -> Outcome:
        """Roll out the members; bar: a tqdm progress bar over the simulated time; prior: a
        sims.estimation.Prior on μ_r for every fit (jaxto.studies.calibration; None: none)."""
        self.planning.restart()
        sc, dt, seg, T = self.scene, self.scene.timestep, self.segment, self.steps
        B, n, mass = len(members), -self.u, sc.object_mass
        q0, v0 = self.start_state(speed)
        stepper = sims.engines.stepper(sc, self.engine, np.tile(q0, (B, 1)), np.tile(v0, (B, 1)), seg, PLAYBACK, LATCH)
        hold = stream.hold(self.c0, n, mass, dt, T, ee_mass=sc.ee_mass)
        comp = controller.compliance(self.c0, COMPLIANCE_STIFFNESS, mass, n, T)
        cartesian = [comp if m.kind == "compliance" else hold for m in members]   # streamed and spliced as such
        adapted = {id(r): sc.adapt(r) for r in (hold, comp)}                        # adapt: the arm's joint rows
        refs = [adapted[id(r)] for r in cartesian]
        aware = [b for b, m in enumerate(members) if m.kind == "aware"]
        rngs = [np.random.default_rng([seed, b]) for b in range(B)]
        samples = [([], []) for _ in range(B)]
        estimates, plans, latency, attempts = [None] * B, [[] for _ in range(B)], [], []
        fits = [[] for _ in range(B)]
        tasks, contact_at = {}, {b: np.inf for b in aware}
        closed = frozenset(b for b in aware if members[b].replan and replan_hz > 0)
        replanning = set(closed)
        k_window, k_plan = int(round(WINDOW / dt)), int(round((WINDOW + BUDGET) / dt))
        period = seg * max(1, int(round(estimation.SENSING_RATE / replan_hz))) if replan_hz > 0 else 0
        parts, k = [], 0

        def plan_for(who, k_switch, first):
            """Fit, predict the state at k_switch, plan all aware members (who: those that act on theirs)."""
            t_switch, fit_s = k_switch * dt, 0.0
            state, fitted = {}, {}           # member -> the task's arguments but `acceleration`; its Estimate
            for b in who:
                t0 = time.perf_counter()
                est = fitted[b] = estimation.fit(*samples[b], prior, noise)
                fit_s += time.perf_counter() - t0
                y, yd = (a[0] for a in estimation.predict(est, t_switch))
                if first:
                    estimates[b] = est
                    yd = yd / (1.0 + members[b].epsilon)
                if np.linalg.norm(yd) < MIN_SPEED:
                    continue
                c, cd = (np.asarray(refs[b].c[k_switch], np.float64), np.asarray(refs[b].cd[k_switch], np.float64))
                state[b] = (y, yd, c, cd, est.friction)
                if b in closed:              # the expected time to contact, and the margin for the fit's error then
                    lead = (contact_at[b] - t_switch if plans[b]
                            else self.planning.guess_contact_time(task(self.params, *state[b])))
                    sd = estimation.motion_sd(est, t_switch + lead)[0]
                    state[b] += (lead, float(np.clip(MARGIN_Z * sd, MIN_MARGIN, CONTACT_MARGIN)))
            if not state:
                return

            def build(b, share):
                """Member b's task, within `share` of the acceleration limit if it re-plans."""
                if b in closed:
                    return closed_loop_task(self.params, *state[b], acceleration=share)
                return task(self.params, *state[b])

            def solve(new):
                """{member: (task, Plan)} of the tasks `new` (member -> task), from the default guess
                (batched: with every planned member, the others from their plan in force), and the
                seconds of the call."""
                order = [b for b in aware if b in new or b in tasks] if self.planning.batched else list(new)
                got, seconds = self.planning.solve([new.get(b, tasks.get(b)) for b in order],
                                                   [None if b in new else plans[b][-1][1].x for b in order],
                                                   [b in new for b in order])
                return {b: (new[b], p) for b, p in zip(order, got) if b in new}, seconds

            new, reserved = {}, set()
            for b in state:
                new[b] = build(b, RESERVE)
                if b in closed and matchable(new[b]):
                    reserved.add(b)
                elif b in closed:
                    new[b] = build(b, 1.0)
            got, solve_s = solve(new)
            retry = [b for b, (_, p) in got.items() if p.status != "converged" and b in reserved]
            if retry:                        # at the full limit: the reserve is for this
                more, seconds = solve({b: build(b, 1.0) for b in retry})
                solve_s += seconds
                got.update({b: more[b] for b in retry if more[b][1].status == "converged"})
            latency.append((fit_s, solve_s, len(state)))
            for b, (tk, p) in got.items():
                attempts.append((b, t_switch, p.status, p.iterations))
                if p.status == "converged" or first:
                    new = stream.stream(scenes.reference(p, sc, T, start=t_switch, adapt=False), dt)
                    cartesian[b] = stream.splice(cartesian[b], new, k_switch, dt)
                    refs[b] = sc.adapt(cartesian[b])    # the arm's joint rows by IK of the curve it plays
                    plans[b].append((t_switch, p))
                    fits[b].append((t_switch, fitted[b]))
                    tasks[b], contact_at[b] = tk, t_switch + p.contact_start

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
        qpos = getattr(stepper, "qpos", None)
        return Outcome(trace, (np.arange(T) + 1) * dt, samples, estimates, plans, latency, attempts, refs, sensed, fits, qpos)
