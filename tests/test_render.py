"""`jaxto render` and `jaxto view`: frames of the replays, keyframes, video, and the CLI's messages."""
import numpy as np
import pytest

from jaxto import cli
from jaxto.cli import display
from jaxto.studies import render
from sims import metrics
from sims.render import GLError

W, H = 160, 120


@pytest.fixture(scope="module")
def aware(halt):
    _, params, plan = halt
    return render.play(plan, params, hold=0.5)


@pytest.fixture(scope="module")
def agnostic(agnostic_plan):
    plan, params = agnostic_plan
    return render.play(plan, params, method="agnostic", hold=1.0)     # the box drifts off after the plan


def box_pixels(renderer, rp, k):
    seg = renderer.frames.segmentation(rp.qpos[k])
    return seg == renderer.stage.model.geom("box").id


def test_recording_does_not_change_the_rollout(halt, aware):
    from jaxto.studies import scenes
    from sims.point import c_engine
    _, params, plan = halt
    ref = scenes.reference(plan, aware.scene, len(aware.qpos))
    plain = c_engine.run_one(aware.scene, ref, *scenes.initial_state(aware.scene, params))
    for a, b in zip(plain, aware.trace):
        np.testing.assert_array_equal(a, b)
    nu, r = aware.scene.dim, aware.scene.tip_radius
    np.testing.assert_allclose(aware.qpos[:, :nu], aware.trace.y)
    np.testing.assert_allclose(aware.qpos[:, nu:] + r * aware.normal, aware.trace.c)


def test_the_render_model_has_the_same_physics(aware):
    from sims.render import staged
    m, s = aware.scene.model(), staged(aware.scene.xml(), {"box": render.BOX})
    assert (m.nq, m.nv, m.nu, m.nbody, m.ngeom) == (s.nq, s.nv, s.nu, s.nbody, s.ngeom)
    assert m.opt.timestep == s.opt.timestep and np.array_equal(m.opt.gravity, s.opt.gravity)
    for field in ("body_mass", "body_inertia", "geom_size", "geom_contype", "geom_conaffinity"):
        np.testing.assert_array_equal(getattr(m, field), getattr(s, field))
    assert s.nlight == m.nlight + 1


def test_a_frame_is_not_blank(aware):
    r = render.Renderer(aware, W, H)
    try:
        k = int(np.flatnonzero(aware.trace.force > 0.1)[0])
        img = r.frame(k)
        box = box_pixels(r, aware, k)
    finally:
        r.close()
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert img.std() > 20.0
    background = np.all(img == img[0, 0], axis=-1)
    assert background.mean() < 0.9
    assert box.sum() > 100                               # the box is in view, at first contact too
    colour = img[box].mean(0)
    assert colour[0] > colour[2] + 30                    # orange, seen through the translucent workspace


def test_the_box_moves_with_the_motion_then_stops(aware):
    marks = render.keyframes(aware)
    labels = [label for _, label in marks]
    assert 6 <= len(marks) <= 8 and labels[0] == "start" and labels[-1] == "end"
    for moment in ("approach", "first contact", "peak force", "halted"):
        assert any(moment in label for label in labels), (moment, labels)
    r = render.Renderer(aware, W, H)
    try:
        x = np.array([np.nonzero(box_pixels(r, aware, k))[1].mean() for k, _ in marks])
    finally:
        r.close()
    halted = next(i for i, label in enumerate(labels) if "halted" in label)
    moving = np.diff(x[:halted + 1])
    assert np.all(moving > 0.5), x                       # the motion (+y) runs left to right in the frame
    np.testing.assert_allclose(x[halted:], x[halted], atol=0.5)     # halted: it stays
    assert x[halted] - x[0] > 20


def test_agnostic_keyframes_show_the_box_and_the_end_effector_apart(aware, agnostic):
    def gaps(rp):
        marks = render.keyframes(rp)
        contact = next(i for i, (_, label) in enumerate(marks) if "first contact" in label)
        d = metrics.gap(rp.trace, rp.normal, rp.scene.half_size)
        return marks[contact + 1:], d

    after, d = gaps(agnostic)
    assert any("apart" in label for _, label in after)
    assert not any("halted" in label for _, label in after)
    assert max(d[k] for k, _ in after) > render.APART
    after, d = gaps(aware)                              # the impact-aware plan keeps contact until it halts
    halted = next(i for i, (_, label) in enumerate(after) if "halted" in label)
    assert all(d[k] < metrics.LOST_GAP for k, _ in after[:halted + 1])


@pytest.mark.filterwarnings("ignore:os.fork")   # reading an MP4 back runs ffmpeg (a fork-exec)
@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_video_has_the_expected_frames_and_size(aware, tmp_path, ext):
    import imageio.v2 as imageio
    path, fps = str(tmp_path / f"halt{ext}"), 10
    n = render.write_video(path, aware, W, H, fps)
    expected = int(np.floor(len(aware.qpos) * aware.scene.timestep * fps)) + 1
    assert n == expected
    frames = imageio.mimread(path)
    assert len(frames) == expected
    assert all(f.shape[:2] == (H, W) for f in frames)
    assert np.std(frames[0]) > 20.0


def test_render_cli_writes_what_it_says(aware, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(render, "replay", lambda *a, **k: aware)
    png, gif = tmp_path / "k.png", tmp_path / "v.gif"
    assert cli.main(["render", "halt", "--keyframes", str(png), "--video", str(gif), "--size", str(W), str(H),
                     "--fps", "5"]) == 0
    out = capsys.readouterr().out
    assert png.stat().st_size > 10_000 and gif.stat().st_size > 1_000
    assert f"wrote {png} (" in out and f"wrote {gif} (" in out and f"{W}x{H}, 5 fps" in out


@pytest.mark.parametrize("argv, flag", [(["--bogus"], "--bogus"), (["--method", "clever"], "--method"),
                                        (["--robot", "hexapod"], "--robot"), (["--fps", "x"], "--fps")])
def test_render_bad_flag_exits_2_naming_it(argv, flag, capsys):
    assert cli.main(["render", "halt", *argv]) == 2
    assert flag in capsys.readouterr().err


@pytest.mark.parametrize("argv, flag", [(["--size", "0", "120"], "--size"), (["--fps", "0"], "--fps"),
                                        (["--video", "out.avi"], "--video"), (["--keyframes", "k.jpg"], "--keyframes"),
                                        (["--speed", "-1"], "--speed")])
def test_render_bad_value_exits_2_naming_it(argv, flag, capsys):
    assert cli.main(["render", "halt", *argv]) == 2
    assert flag in capsys.readouterr().err


@pytest.fixture(scope="module")
def turning():
    from jaxto.planning.planner import Planner
    planner, params = Planner.from_scenario("halt_offcentre")
    plan = planner.solve(params)
    return plan, render.play(plan, params, hold=0.3)


def test_a_rotating_object_turns_as_planned_in_its_render(turning):
    plan, rp = turning
    assert plan.status == "converged" and rp.scene.shape == "box"
    t = rp.time
    end = int(np.searchsorted(t, plan.time[-1]))
    assert abs(plan.traj["th"][-1, 2]) > 0.1                           # the plan turns the box
    assert abs(rp.qpos[end, 2] - plan.traj["th"][-1, 2]) < 0.01        # and so does the replay, as planned
    contact = (t > plan.contact_start + 0.02) & (t <= plan.time[-1])
    assert np.max(rp.gap[contact]) < 1e-3                              # MuJoCo's distance: contact kept
    assert abs(rp.trace.force.max() - rp.planned_force.max()) < 0.1 * rp.planned_force.max()
    labels = [label for _, label in render.keyframes(rp)]
    assert any("first contact" in x for x in labels) and any("peak force" in x for x in labels)
    r = render.Renderer(rp, W, H)
    try:
        obj = r.stage.model.geom("obj").id
        x = [np.nonzero(r.frames.segmentation(rp.qpos[k]) == obj)[1] for k in (0, end)]
    finally:
        r.close()
    assert min(len(a) for a in x) > 100                                # in view, painted by its own name
    assert x[1].mean() - x[0].mean() > 10                              # carried along the motion (left to right)


@pytest.mark.parametrize("argv", [["--method", "agnostic"], ["--robot", "arm"]])
def test_a_rotating_object_renders_the_aware_plan_on_the_point_robot_only(argv, capsys):
    assert cli.main(["render", "halt_offcentre", *argv]) == 2
    assert 'object.model = "rigid"' in capsys.readouterr().err


def test_render_without_the_extra_exits_2_saying_how_to_install(monkeypatch, capsys):
    import importlib.util
    find = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "imageio" else find(name, *a))
    assert cli.main(["render", "halt"]) == 2
    assert 'pip install ".[render]"' in capsys.readouterr().err


def test_a_gl_failure_exits_2_saying_how_to_fix_it(aware, monkeypatch, capsys):
    def no_gl(*a, **k):
        raise GLError("no OpenGL context for MuJoCo's renderer (test)")
    monkeypatch.setattr(render, "replay", lambda *a, **k: aware)
    monkeypatch.setattr(render, "Renderer", no_gl)
    assert cli.main(["render", "halt"]) == 2
    assert "MUJOCO_GL=egl" in capsys.readouterr().err


def test_view_without_a_display_exits_2_suggesting_render(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(display.platform, "system", lambda: "Linux")
    assert cli.main(["view", "halt"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no display" in err and "jaxto render halt" in err


def test_view_whose_viewer_does_not_start_exits_2_suggesting_render(monkeypatch, capsys):
    monkeypatch.setenv("DISPLAY", ":987")               # no such X server
    assert cli.main(["view", "halt"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "did not start" in err and "jaxto render halt" in err


def test_headless_gl_is_egl_unless_set_or_displayed(monkeypatch):
    monkeypatch.setattr(display.platform, "system", lambda: "Linux")
    env = {}
    assert display.choose_gl(env) == "egl" and env["MUJOCO_GL"] == "egl"
    assert display.choose_gl({"MUJOCO_GL": "osmesa"}) == "osmesa"
    assert display.choose_gl({"DISPLAY": ":0"}) is None
    assert display.choose_gl({"WAYLAND_DISPLAY": "wayland-0"}) is None


def test_study_keyframes_one_per_method(halt, agnostic_plan, tmp_path):
    from jaxto.studies import study_keyframes
    _, params, plan = halt
    lines = []
    paths = study_keyframes.write_methods(str(tmp_path), "halt", "floating",
                                          {"aware": (plan, params), "agnostic": agnostic_plan}, lines.append)
    assert [p.rsplit("/", 1)[1] for p in paths] == [f"keyframes_{m}.png" for m in render.METHODS] and not lines
    assert all((tmp_path / f"keyframes_{m}.png").stat().st_size > 10_000 for m in render.METHODS)


def test_study_keyframes_are_skipped_in_one_line_without_the_extra(monkeypatch, tmp_path):
    from jaxto.studies import study_keyframes
    monkeypatch.setattr(render, "available", lambda: False)
    lines = []
    assert study_keyframes.write_methods(str(tmp_path), "halt", "floating", {}, lines.append) == []
    assert study_keyframes.write_runs(str(tmp_path), None, {}, [], lines.append) == []
    assert lines == [study_keyframes.SKIPPED] * 2 and 'pip install ".[render]"' in lines[0]
    assert not list(tmp_path.iterdir())


def test_a_point_rollout_replays_from_its_trace(halt, aware):
    from jaxto.studies import study_keyframes
    _, params, _ = halt
    rp = study_keyframes.from_trace(aware.scene, aware.trace, aware.planned_force, params, "aware", "converged")
    np.testing.assert_allclose(rp.qpos, aware.qpos, atol=1e-12)
    np.testing.assert_allclose(rp.normal, aware.normal)
    assert render.keyframes(rp) == render.keyframes(aware)


def test_experiment_keyframes_of_the_arm_without_its_joint_angles_are_skipped_in_one_line(tmp_path):
    from jaxto.studies import study_keyframes
    from sims.arm.scene import ArmScene
    lines = []
    runs = [({"replan_hz": 20.0, "speed": 0.66}, {"trace": None, "qpos": None})]     # MJX records no joint angles
    assert study_keyframes.write_runs(str(tmp_path), ArmScene(), {}, runs, lines.append) == []
    assert len(lines) == 1 and "arm" in lines[0] and "C engine" in lines[0]
