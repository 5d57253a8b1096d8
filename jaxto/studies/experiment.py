"""The paper's robot experiment, in simulation (`jaxto experiment`).

A 20 kg object enters a tracking window at a given speed and slows by rolling friction; its
position is tracked at 100 Hz with noise σ; when the window closes its motion is fitted
(sims.estimation), the plan is computed for its predicted state (osqp Planner, warm) and streamed at
200 Hz to the impedance controller; the contact force is recorded. The compliance-only baseline
(K = 10 N/m, critically damped: the paper's K = 10, λ = 1) runs on the same rollout batch, from the
same state. `--replan HZ` re-estimates and re-plans during the approach (jaxto.studies.pipeline).

Robots: a sims.robots name picks the scene (jaxto.studies.scenes.scene) and its engines
(sims.engines): "point" (alias "floating"), the end-effector body of sims.point, MJX by default;
"arm", the 7-joint LWR of sims.arm (C engine by default: its MJX stepper compiles and runs slowly
on CPU), fed the same Cartesian references through IK (ArmScene.adapt), its contact latched from
the tool's force sensor at 100 Hz.
"""
from __future__ import annotations

import time

import numpy as np

import sims.engines
from jaxto.problem import scenario
from jaxto.studies import calibration, first_touch, scenes
from jaxto.studies.pipeline import LATCH, PLAYBACK, Member, Pipeline, Planning
from sims import estimation, metrics

FRICTION = 0.005         # the true rolling-friction coefficient by default (a cart on hard wheels)
DURATION = 3.0           # s simulated from the window's opening
PAPER_SPEEDS = (0.66, 0.88)


def default_engine(robot):
    """The engine a robot (a sims.robots name) runs the experiment in unless told otherwise."""
    return sims.engines.default_engine(scenes.scene_class(robot))


def check(speeds=(), noise=0.0, replan=0.0, friction=0.0, robot="point", engine=None, calibration=0.0):
    """Bad options as ScenarioError naming the flag (exit code 2), before anything is planned.

    engine None: the robot's default (not checked)."""
    for v in speeds:
        if not (np.isfinite(v) and v > 0):
            raise scenario.ScenarioError(f"--speed: must be a positive number of m/s (got {v})")
    if not (np.isfinite(noise) and noise >= 0):
        raise scenario.ScenarioError(f"--noise: must be a non-negative number of metres (got {noise})")
    if not (np.isfinite(replan) and 0 <= replan <= estimation.SENSING_RATE):
        raise scenario.ScenarioError(f"--replan: a rate in Hz, 0 (off) to the sensing rate "
                                     f"{estimation.SENSING_RATE:g} (got {replan})")
    if not (np.isfinite(friction) and friction >= 0):
        raise scenario.ScenarioError(f"--friction: must not be negative (got {friction})")
    if not (np.isfinite(calibration) and calibration >= 0):
        raise scenario.ScenarioError(f"--calibration: a non-negative number of seconds (got {calibration})")
    kind = scenes.scene_class(robot)
    if engine is None:
        return
    if engine not in sims.engines.ENGINES:
        raise scenario.ScenarioError(f"--engine: one of {sims.engines.ENGINES} (got {engine!r})")
    if engine not in kind.engines:
        raise scenario.ScenarioError(f"--engine {engine}: not available for --robot {robot} "
                                     f"(one of {sorted(kind.engines)})")


class Experiment:
    """The pipeline of one scenario, robot and engine; planner and estimator compiled (warm) at construction."""

    def __init__(self, source="halt", robot="point", engine=None, friction=FRICTION, duration=DURATION,
                 log=lambda m: None, planner=None, calibration=calibration.DURATION):
        """planner: an osqp Planner of the scenario's structure to share (jaxto.studies.pipeline.Planning);
        calibration: seconds of the calibration throw before each run (jaxto.studies.calibration; 0: none,
        μ_r fitted from each tracking window alone)."""
        check(friction=friction, robot=robot, calibration=calibration)
        if engine is None:
            engine = default_engine(robot)
        check(robot=robot, engine=engine)
        self.structure, self.params = scenes.task(source, robot)
        self.robot, self.engine, self.log = robot, engine, log
        self.scene = scenes.scene(self.params, robot, rolling_friction=float(friction))
        self.planning = Planning(self.structure, self.params, planner=planner)
        self.pipelines = {}
        self.duration, self.calibration = duration, calibration
        self.warm_up()

    def warm_up(self, batch=1):
        """Compile the estimator and the batched planner (for `batch` tasks) on the nominal task."""
        t0 = time.perf_counter()
        t = np.arange(1, 21) * 0.01
        estimation.fit(t, np.outer(t, self.params["initial"]["velocity"]))
        self.planning.warm_up(self.params, batch)      # every run's first plan starts from its hot start
        self.log(f"compiled the estimator and the planner for {batch} task(s) in {time.perf_counter() - t0:.1f} s")

    def pipeline(self, engine=None) -> Pipeline:
        engine = engine or self.engine
        if engine not in self.pipelines:
            self.pipelines[engine] = Pipeline(self.planning, self.params, self.scene, engine, self.duration)
        return self.pipelines[engine]

    def prior(self, speed, noise=estimation.NOISE, seed=0, engine=None):
        """The Prior on μ_r from the calibration throw at `speed` (None: no calibration)."""
        return calibration.throw(self.pipeline(engine), speed, noise, seed, self.calibration)

    def evaluate(self, out):
        """sims metrics of every member of an Outcome."""
        n = -self.pipeline().u
        return metrics.evaluate(out.trace, self.scene.timestep, n, self.scene.half_size, *scenes.workspace(self.params))

    def run(self, speed, noise=estimation.NOISE, replan=0.0, seed=0) -> tuple[dict, dict]:
        """(the JSON summary, the curves) of one run: the impact-aware pipeline and the compliance baseline."""
        check([speed], noise, replan)
        prior = self.prior(speed, noise, seed)
        out = self.pipeline().run([Member("aware", 0.0, replan > 0), Member("compliance")], speed, noise, replan, seed,
                                  self.log, prior=prior)
        m = self.evaluate(out)
        est, plans = out.estimates[0], out.plans[0]
        t_plan, first = plans[0]
        y, yd = estimation.predict(est, t_plan)
        fit_s, solve_s, _ = out.latency[0]
        peak, base = float(m["peak_force"][0]), float(m["peak_force"][1])
        summary = {"speed": float(speed), "r2": est.r2, "estimated_velocity": float(np.linalg.norm(yd[0])),
                   "latency_ms": 1e3 * (fit_s + solve_s), "peak_force": peak, "baseline_peak_force": base,
                   "ratio": base / peak if peak > 0 else float("inf"),
                   "contact_lost": bool(m["contact_lost"][0]), "halted": bool(m["halted"][0]),
                   "baseline_halted": bool(m["halted"][1]), "planned_peak_force": plans[-1][1].peak_force,
                   "plan_status": first.status, "estimated_friction": est.friction, "noise": float(noise),
                   "friction_prior": prior and prior._asdict(),
                   "replan_hz": float(replan), "plans": len(plans),
                   "replan_latency_ms": [1e3 * (a + b) for a, b, _ in out.latency[1:]],
                   "diverged": bool(m["diverged"][0]), "engine": self.engine, "robot": self.robot,
                   "first_touch": first_touch.breakdown(out, 0, self.pipeline().u, self.scene.timestep, PLAYBACK,
                                                        LATCH)}
        if out.sensed is not None:       # the tool's force sensor at 100 Hz (the arm)
            summary["sensor_peak_force"], summary["baseline_sensor_peak_force"] = (
                float(out.sensed[i][:, 1].max(initial=0.0)) for i in (0, 1))
        u = self.pipeline().u
        curves = {"time": out.time, "force": out.trace.force[0], "baseline_force": out.trace.force[1],
                  "planned_force": np.asarray(out.refs[0].fn, np.float64),
                  "object": out.trace.y[0] @ u, "object_velocity": out.trace.yd[0] @ u, "ee": out.trace.c[0] @ u,
                  "object_face": out.trace.y[0] @ u + self.scene.half_size,
                  "sample_time": out.samples[0][0], "sample_object": out.samples[0][1] @ u,
                  "trace": out.trace,     # (2, T, ...): the aware member, then compliance (the keyframes)
                  "qpos": out.qpos}       # (2, T, nq) or None: their joint positions, where recorded (the arm)
        return summary, curves
