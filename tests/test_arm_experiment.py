"""`jaxto experiment --robot arm`: the pipeline on the 7-joint arm (C engine), and its segment stepper against the
arm's one-shot rollout."""
import importlib.resources

import numpy as np
import pytest

from jaxto import cli
from jaxto.studies import experiment
from sims import controller, friction, stream
from sims.arm import c_engine
from sims.arm import controller as arm_controller
from sims.arm.scene import ArmScene
from sims.arm.stepping import ArmCStepper

U = np.array([0.0, 1.0, 0.0])
FIELDS = ("speed", "r2", "estimated_velocity", "latency_ms", "peak_force", "baseline_peak_force", "ratio",
          "contact_lost", "halted")


@pytest.fixture(scope="module")
def arm_run():
    ex = experiment.Experiment("halt", robot="arm", engine="c")   # its own planner: within the arm's stiffness limit
    summary, curves = ex.run(0.66, noise=0.0)      # σ = 0: the open-loop plan meets the object as planned
    return ex, summary, curves


def test_the_arm_pipeline_halts_at_066_with_the_json_fields_of_the_point_robot(arm_run):
    _, s, _ = arm_run
    assert set(FIELDS) <= set(s) and s["robot"] == "arm" and s["engine"] == "c"
    assert s["plan_status"] == "converged" and not s["diverged"]
    assert not s["contact_lost"] and s["halted"] and not s["baseline_halted"]
    assert s["ratio"] >= 5 and s["ratio"] == pytest.approx(s["baseline_peak_force"] / s["peak_force"])
    assert abs(s["peak_force"] - s["planned_peak_force"]) <= 0.1 * s["planned_peak_force"]
    # the tool's force sensor at 100 Hz (less the tip's inertia) against MuJoCo's contact solution, on a smooth force
    assert s["sensor_peak_force"] == pytest.approx(s["peak_force"], rel=0.02)


def test_the_arm_run_conserves_momentum(arm_run):
    ex, s, c = arm_run
    dt, mass, mu = ex.scene.timestep, ex.scene.object_mass, ex.scene.rolling_friction
    v0 = ex.pipeline().start_state(s["speed"])[1][:3] @ U          # the object entering the window (float32)
    v = np.concatenate([[v0], c["object_velocity"]])               # along the motion; rows after each step
    drag = np.array([friction.force(np, w, mu, mass) for w in v[:-1]])   # on the velocity before each step
    contact = -c["force"].sum() * dt                                 # n·f pushes against the motion
    assert c["force"].max() > 10 and v[-1] < 0.02
    # to MuJoCo's constraint-solver tolerance (its efc_force is exact only at convergence: 3e-7 N s here, one step)
    assert abs(mass * (v[-1] - v[0]) - (contact + drag.sum() * dt)) <= 1e-6 * mass * v0


@pytest.fixture(scope="module")
def arm_hold(arm_run):
    """(scene with friction, the arm's hold at c0 over the pipeline's row count: IK compiled once)."""
    sc = ArmScene(rolling_friction=0.01)
    return sc, sc.adapt(stream.hold(0.5 * U, -U, sc.object_mass, sc.timestep, arm_run[0].pipeline().steps,
                                    ee_mass=sc.ee_mass))


def test_streaming_and_splicing_carry_the_joint_rows(arm_hold):
    sc, a = arm_hold
    t = np.arange(len(a.fn)) * sc.timestep
    b = a._replace(q=a.q + 0.05 * np.sin(9 * t)[:, None].astype(np.float32))
    s = stream.stream(b, sc.timestep)
    np.testing.assert_allclose(s.q[::10], b.q[::10])                       # the 200 Hz samples pass through
    np.testing.assert_allclose(s.q[5:-10:10], 0.5 * (b.q[0:-10:10] + b.q[10::10]), atol=1e-6)   # linear between
    k, blend = 300, int(round(stream.BLEND / sc.timestep))
    sp = stream.splice(a, s, k, sc.timestep)
    np.testing.assert_array_equal(sp.q[:k + 1], a.q[:k + 1])
    np.testing.assert_allclose(sp.q[k + blend:], s.q[k + blend:])
    x = ((np.arange(k, k + blend) - k) / blend)[:, None]
    g = 1 - x**3 * (10 - 15 * x + 6 * x**2)                         # the offset at k faded out
    offset = (a.q[k] - s.q[k]) + x * stream.BLEND * (a.qd[k] - s.qd[k])
    np.testing.assert_allclose(sp.q[k:k + blend], s.q[k:k + blend] + g * offset, atol=1e-6)


def test_the_feed_forward_is_the_mean_acceleration_over_a_tick(arm_hold):
    sc, a = arm_hold
    dt, t = sc.timestep, np.arange(len(a.fn)) * sc.timestep
    qd = (0.3 * np.sin(40 * t))[:, None] * np.ones(7)
    ref = a._replace(qd=qd.astype(np.float32), qdd=(12 * np.cos(40 * t))[:, None] * np.ones((1, 7)))
    clock = controller.start_clock(np, 3)
    for k in (100, 437):
        row = arm_controller.row_at(np, ref, clock, k * dt, dt)
        hold = arm_controller.CONTROL_PERIOD                     # the torques are held this long
        mean = 0.3 * (np.sin(40 * (k * dt + hold)) - np.sin(40 * k * dt)) / hold
        np.testing.assert_allclose(row.qdd, mean, rtol=1e-5, atol=1e-5)
        assert abs(mean - ref.qdd[k, 0]) > 0.5                   # not the row at the tick's start


def test_the_segment_stepper_replays_the_one_shot_rollout(arm_hold):
    sc, ref = arm_hold
    ref = ref._replace(**{f: getattr(ref, f)[:600] for f in stream.ROWS})
    q0, v0 = sc.initial_state(0.36 * U, 0.3 * U, 0.5 * U, -U)          # the face meets the held tip after ~0.15 s
    record = {}
    one = c_engine.run_one(sc, ref, q0, v0, record=record)
    st = ArmCStepper(sc, q0[None], v0[None])
    parts = [st.advance([ref], n) for n in (190, 230, 180)]          # segments across control ticks
    y, yd, c, force = (np.concatenate([p[i][0] for p in parts]) for i in (0, 1, 2, 4))
    np.testing.assert_allclose(y[:-1], one.y[1:], atol=1e-12)         # run_one records before a step, the stepper after
    np.testing.assert_allclose(c[:-1], one.c[1:], atol=1e-12)
    np.testing.assert_allclose(force, one.force, atol=1e-9)
    np.testing.assert_allclose(np.asarray(st.sensed[0]), record["sensed"][:, :2], atol=1e-9)
    assert st.latched[0] and force.max() > 50                             # an unplanned impact on the stiff hold
    before = np.vstack([v0[None, :3], yd[:-1]])
    drag = sum(friction.force(np, w, 0.01, sc.object_mass) for w in before) * sc.timestep
    impulse = drag - force.sum() * sc.timestep * U                       # n·f pushes along −y
    np.testing.assert_allclose(sc.object_mass * (yd[-1] - v0[:3]), impulse, atol=1e-6 * sc.object_mass * 0.3)


def _one_dimensional(tmp_path):
    raw = (importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()
    for a, b in (("dimension = 3", "dimension = 1"), ("[0.0, 0.0, 0.0]", "[0.0]"), ("[0.0, 0.65, 0.0]", "[0.65]"),
                 ("[0.0, 0.5, 0.0]", "[0.5]"), ("[-0.1, 0.2, -0.1]", "[0.2]"), ("[0.1, 1.0, 0.1]", "[1.0]")):
        raw = raw.replace(a, b)
    path = tmp_path / "halt_1d.toml"
    path.write_text(raw)
    return str(path)


@pytest.mark.parametrize("robot, named", [("humanoid", "--robot"), ("arm", "--robot arm: needs dimension = 3")])
def test_a_bad_robot_exits_2_naming_the_flag(capsys, tmp_path, robot, named):
    source = "halt" if robot == "humanoid" else _one_dimensional(tmp_path)
    assert cli.main(["experiment", source, "--robot", robot, "--speed", "0.66"]) == 2
    assert named in capsys.readouterr().err
