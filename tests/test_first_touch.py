"""The first touch in closed loop (C engine, σ = 1 mm, re-planning at 20 Hz): its force within the bound of the plan on
both robots, its breakdown summing to the measured closing speed, and the "touch" playback's coast."""
import numpy as np
import pytest

from jaxto.studies import experiment
from sims import controller, stream

# the measured peak (MuJoCo's contact force at every step) against the planned peak: within 25 % on both robots
BOUND = {"point": 1.25, "arm": 1.25}
PARTS = ("estimate_speed", "plan_speed", "streaming_speed", "tracking_speed")


@pytest.fixture(scope="module", params=["point", "arm"])
def closed_loop(request):
    ex = experiment.Experiment("halt", robot=request.param, engine="c")
    summary, curves = ex.run(0.66, replan=20.0, seed=0)
    return request.param, summary, curves, ex


def test_the_first_touch_is_within_the_bound_of_the_plan(closed_loop):
    robot, s = closed_loop[:2]
    touch = s["first_touch"]
    assert s["plan_status"] == "converged" and not s["diverged"]
    assert not s["contact_lost"] and s["halted"]
    assert touch["force"] <= BOUND[robot] * s["planned_peak_force"], touch
    assert s["peak_force"] <= BOUND[robot] * s["planned_peak_force"], s
    assert touch["latch_delay"] == pytest.approx(0.0, abs=1e-12)     # latched on the contact force at the touch


def test_the_breakdown_sums_to_the_measured_closing_speed(closed_loop):
    touch = closed_loop[1]["first_touch"]
    assert touch["closing_speed"] > 0                        # the object met the tip: it was closing
    assert sum(touch[k] for k in PARTS) == pytest.approx(touch["closing_speed"], abs=1e-9)
    assert abs(touch["estimate_position_at_touch"]) < 3e-3 and touch["plans_before"] >= 2
    # the controller follows the re-planned reference (its take-overs one curve, the arm's joint rows IK of it,
    # the feed-forward the tick's mean): under 1.5 mm/s of tracking error at the touch on both robots
    assert abs(touch["tracking_speed"]) < 1.5e-3, touch


def test_the_touch_playback_coasts_from_the_contact_row_until_contact_is_measured():
    dt, steps, u = 5e-4, 400, np.array([0.0, 1.0, 0.0])
    t = np.arange(steps) * dt
    ref = stream.hold(np.zeros(3), -u, 20.0, dt, steps)
    ref = ref._replace(c=(0.3 * t + t**2)[:, None] * u, cd=(0.3 + 2 * t)[:, None] * u,
                       fn=np.full(steps, 5.0, np.float32), contact_time=np.float32(0.05), coast=np.float32(-0.05) * u)
    clock = controller.start_clock(np, 3)
    i = 100                                                 # the contact row: 0.05 s
    before = controller.row_at(np, ref, clock, 0.04, dt, coast=True)
    np.testing.assert_allclose(before.c, ref.c[80], atol=1e-7)     # the plan's own rows until then
    for tau in (0.01, 0.1, 0.54):            # the last past the guard's delay: slowing by GUARD more
        g = max(tau - controller.GUARD_DELAY, 0.0)
        a = -0.05 - controller.GUARD * (g > 0)
        row = controller.row_at(np, ref, clock, i * dt + tau, dt, coast=True)
        np.testing.assert_allclose(row.c, ref.c[i] + ref.cd[i] * tau - (0.025 * tau**2 + 0.5 * controller.GUARD * g**2) * u,
                                   atol=1e-7)
        np.testing.assert_allclose(row.cd, ref.cd[i] - (0.05 * tau + controller.GUARD * g) * u, atol=1e-7)
        np.testing.assert_allclose(row.cdd, a * u, atol=1e-7)
        assert row.fn == 0.0                                 # no planned force before the touch
    hold = ref._replace(contact_time=np.float32(0.0))                # no planned contact: the rows, no coast
    np.testing.assert_allclose(controller.row_at(np, hold, clock, 0.15, dt, coast=True).c, ref.c[300], atol=1e-7)
    late = controller.latch(np, "touch", ref, clock, 0.1, np.array([0.0, 0.07, 0.0]), 1.0, dt)
    assert late.latched and late.tau0 == pytest.approx(0.1)        # late: the contact stage at its own time
    early = controller.latch(np, "touch", ref, clock, 0.03, np.array([0.0, 0.01, 0.0]), 1.0, dt)
    assert early.tau0 == pytest.approx(0.05)                        # early: it starts on the touch
    for c, t in ((late, 0.1), (early, 0.03)):
        row = controller.row_at(np, ref, c, t, dt, coast=True)
        np.testing.assert_allclose(row.c, [0.0, 0.07 if c is late else 0.01, 0.0], atol=1e-6)   # from where the tip is
        for share in (0.0, 0.5, 1.0, 2.0):         # the planned force fades in over FORCE_RAMP from the latch
            row = controller.row_at(np, ref, c, t + share * controller.FORCE_RAMP, dt, coast=True)
            assert row.fn == pytest.approx(5.0 * min(share, 1.0), abs=1e-6)


def test_the_arm_run_is_replayed_from_the_joint_angles_it_recorded(closed_loop, tmp_path):
    """The arm's C-engine pipeline records its joints each step: they give the Trace (object, tip by the
    kinematics) and the experiment's keyframe strips (`jaxto experiment --robot arm --out`)."""
    import mujoco

    from jaxto.studies import render, study_keyframes
    robot, summary, curves, ex = closed_loop
    if robot != "arm":
        pytest.skip("the point robot is replayed from its Trace")
    q, tr = curves["qpos"], curves["trace"]
    assert q.shape[:2] == tr.force.shape
    np.testing.assert_array_equal(q[..., :3], tr.y)
    m = ex.scene.model()
    d, site = mujoco.MjData(m), m.site("ft").id
    for b in range(2):
        for k in range(0, q.shape[1], 97):     # c: the tip centre (the site) plus r along the normal (float32: |n| ± 1e-7)
            d.qpos[:] = q[b, k]
            mujoco.mj_kinematics(m, d)
            assert np.linalg.norm(tr.c[b, k] - d.site_xpos[site]) == pytest.approx(ex.scene.tip_radius, abs=1e-9)
    if not render.available():
        pytest.skip("the render extra is not installed")
    paths = study_keyframes.write_runs(str(tmp_path), ex.scene, ex.params, [(summary, curves)], print)
    assert [p.rsplit("/", 1)[1] for p in paths] == ["keyframes_0.66_replan.png", "keyframes_0.66_compliance.png"]
    assert all((tmp_path / p.rsplit("/", 1)[1]).stat().st_size > 10_000 for p in paths)
