"""A plan replayed in MuJoCo's C engine and rendered: keyframes at the moments that matter, the strip, the video.

`replay` plans a scenario (impact-aware, impact-agnostic, or none for compliance-only), plays it
on the point end-effector or the arm and records every step's joint positions; `keyframes` picks
the frames (approach, first contact, peak force, apart, halted, end); `write_keyframes` draws the
strip with the planned and measured force beneath it; `write_video` writes a real-time MP4 or GIF.
The workspace box is drawn translucent and a force arrow over the contact; the physics model is
never changed (sims.render). Video needs the render extra (`pip install ".[render]"`: imageio,
imageio-ffmpeg), see docs/rendering.md.
"""
from __future__ import annotations

import importlib.util
import os
import warnings
from typing import NamedTuple

import numpy as np

from jaxto.planning.planner import Planner
from jaxto.problem import scenario
from jaxto.studies import baselines, scenes
from sims import engines, metrics, render
from sims.controller import CONTACT_FORCE
from sims.rigid.scene import run_c as run_rigid
from sims.trace import Trace

METHODS = ("aware", "agnostic", "compliance")
BOX, TIP = (0.9, 0.5, 0.12, 1.0), (0.25, 0.3, 0.4, 1.0)
WORKSPACE, TABLE, FORCE = (0.2, 0.5, 0.95, 0.15), (0.55, 0.55, 0.5, 1.0), (0.85, 0.1, 0.1, 1.0)
ROD_LENGTH, ROD_RADIUS = 0.15, 0.02          # m: the point end-effector drawn as a rod behind its tip
ARROW_PER_NEWTON, ARROW_MAX = 0.01, 0.4       # m/N and m: the force arrow over the contact
OBJECT_GEOMS = (("box", BOX), ("obj", BOX), ("tip", TIP))   # painted where the scene has them (obj: sims.rigid)
APART = 0.01                                  # m: a tip–face gap that shows in a frame


class Replay(NamedTuple):
    """One rollout to render: the scene, its Trace (T rows, row k at time (k+1)·timestep), the joint
    positions qpos (T, nq), the planned normal force (T,) [N] (zeros for compliance-only), the contact
    normal n (3,) (a rotating object's: (T, 3), per row), the workspace (lo, hi) [m], the method, the plan's
    status ("" for compliance) and, where the scene gives it exactly, the tip–object distance gap (T,) [m]
    (None: from the Trace along n, sims.metrics.gap)."""
    scene: object
    trace: Trace
    qpos: np.ndarray
    planned_force: np.ndarray
    normal: np.ndarray
    workspace: tuple
    method: str
    status: str
    gap: np.ndarray | None = None

    @property
    def time(self) -> np.ndarray:
        return (np.arange(len(self.qpos)) + 1) * self.scene.timestep


def available() -> bool:
    """Whether the render extra (imageio) is importable."""
    return importlib.util.find_spec("imageio") is not None


def replay(source, robot="point", method="aware", speed=None, hold=1.0) -> Replay:
    """Plan `source` (a scenario file or built-in name) with `method` (METHODS) and `play` it.

    robot: a sims.robots name, "point" or "arm" (scenes.scene); speed: the object's initial speed [m/s] (None: the
    scenario's), planned for; compliance-only plans the aware task for its duration.
    """
    if method not in METHODS:
        raise scenario.ScenarioError(f"--method: one of {METHODS} (got {method!r})")
    if speed is not None and not (np.isfinite(speed) and speed > 0):
        raise scenario.ScenarioError(f"--speed: must be a positive number of m/s (got {speed})")
    if scenario.load(source)[0].body is not None:
        _rotating(robot, method)
    if method == "agnostic":
        structure, params = baselines.agnostic_task(source)
        planner = Planner(structure, params)
    else:
        planner, params = Planner.from_scenario(source)
    if speed is not None:
        v = np.asarray(params["initial"]["velocity"], float)
        params = scenario.set_path(params, "initial.velocity", speed * v / np.linalg.norm(v))
    return play(planner.solve(params), params, robot, method, hold)


def play(plan, params, robot="point", method="aware", hold=1.0) -> Replay:
    """Play the plan of the task `params` in MuJoCo's C engine for its duration and `hold` seconds more.

    method "compliance": instead of the plan, wait at c0 with K = baselines.COMPLIANCE_STIFFNESS (the
    plan gives the scene and the duration). A rotating object's plan (object.model = "rigid") plays in its
    own scene (sims.rigid.scene: the object turning on x, y slides and a z hinge, the point robot's tip),
    impact-aware only."""
    if plan.structure.body is not None:
        _rotating(robot, method)
        return _play_rigid(plan, params, hold)
    sc = scenes.scene(params, robot)
    steps = scenes.steps_for([plan], sc, hold)
    if method == "compliance":
        ref, status = scenes.compliance(sc, params, baselines.COMPLIANCE_STIFFNESS, steps), ""
        planned = np.zeros(steps)
    else:
        ref, status = scenes.reference(plan, sc, steps), plan.status
        planned = np.asarray(ref.fn, np.float64)
    tr, qpos = engines.replay(sc, ref, *scenes.initial_state(sc, params))
    return Replay(sc, tr, qpos, planned, np.asarray(plan.normal), scenes.workspace(params), method, status)


def _rotating(robot, method):
    if robot != "point" or method != "aware":
        raise scenario.ScenarioError(f'render: the rotating object (object.model = "rigid") is rendered with '
                                     f'--robot point --method aware (got --robot {robot} --method {method})')


def _play_rigid(plan, params, hold) -> Replay:
    """The rigid plan played in MuJoCo's C engine (sims.rigid.scene.run_c), as a Replay: the object's (x, y, 0),
    the tip's surface point c = tip centre + r n(t), the measured and planned normal force, MuJoCo's gaps."""
    sc, ref, q0, v0 = scenes.rigid_setup(plan, params, hold)
    rec = {}
    gap = run_rigid(sc, ref, q0, v0, rec)[2]
    flat = lambda a: np.pad(a, ((0, 0), (0, 1)))                           # noqa: E731 (x, y) → (x, y, 0)
    n = flat(ref[4])
    trace = Trace(flat(rec["qpos"][:, :2]), flat(rec["qvel"][:, :2]), flat(rec["qpos"][:, 3:]) + sc.tip_radius * n,
                  flat(rec["qvel"][:, 3:]), rec["force"])
    planned = np.sum(ref[3] * ref[4], axis=1)
    return Replay(sc, trace, rec["qpos"], planned, n, scenes.workspace(params), "aware", plan.status, gap)


PRIORITY = ("first contact", "peak force", "halted", "apart", "end", "start", "approach", "")


def _rank(label):
    return min(PRIORITY.index(part) for part in label.split(", "))


def keyframes(rp: Replay, count=7) -> list:
    """[(row, label)] of at most `count` frames in time order: start, approach, first contact, peak force,
    apart (a tip–face gap over APART after the peak), halted (the object slower than metrics.HALT_SPEED
    from then on and against the tip at the end, as sims.metrics has it), end. Moments within 2 % of the duration share a frame (labels joined by ", "); the
    longest gaps between frames are split until there are `count`, the least telling (PRIORITY) left out
    when there are more."""
    f, T = np.nan_to_num(rp.trace.force), len(rp.qpos)
    touch = np.flatnonzero(f > CONTACT_FORCE)
    marks = {}

    def mark(k, label):
        near = [j for j in marks if abs(j - k) <= T // 50]
        if near:
            marks[near[0]] = marks[near[0]] + f", {label}"
        else:
            marks[k] = label

    mark(0, "start")
    if len(touch):
        kc, kp = int(touch[0]), int(np.argmax(f))
        mark(kc // 2, "approach")
        mark(kc, "first contact")
        mark(kp, "peak force")
        gap = metrics.gap(rp.trace, rp.normal, rp.scene.half_size) if rp.gap is None else rp.gap
        apart = np.flatnonzero(gap[kp:] > APART)
        moving = np.flatnonzero(np.linalg.norm(rp.trace.yd[kc:], axis=-1) >= metrics.HALT_SPEED)
        halt = kc + (int(moving[-1]) + 1 if len(moving) else 0)
        late = [(halt, "halted")] if halt < T and gap[-1] <= metrics.LOST_GAP else []
        late += [(kp + int(apart[0]), "apart")] if len(apart) else []
        for k, label in sorted(late):
            mark(k, label)
    mark(T - 1, "end")
    while len(marks) > count:
        del marks[max(marks, key=lambda k: (_rank(marks[k]), k))]
    rows = sorted(marks)
    while len(rows) < count and np.max(np.diff(rows), initial=0) >= 2:
        i = int(np.argmax(np.diff(rows)))
        mid = (rows[i] + rows[i + 1]) // 2
        marks[mid] = "approach" if len(touch) and mid < touch[0] else ""
        rows.insert(i + 1, mid)
    return [(k, marks[k]) for k in rows]


class Stage:
    """What a frame of a Replay shows, for any viewer: its own model (sims.render.staged: box and tip painted),
    the constant decor (the table under the object, the translucent workspace box), each row's decor, and
    a camera from the side of the motion that frames the whole replay."""

    def __init__(self, rp: Replay):
        xml = rp.scene.xml()
        self.rp, self.model = rp, render.staged(xml, {g: c for g, c in OBJECT_GEOMS if f'name="{g}"' in xml})
        lo, hi = (np.asarray(a, float) for a in rp.workspace)
        self.rod = rp.scene.robot != "arm"
        rows = slice(None, None, max(1, len(rp.qpos) // 50))
        n = self._normal(rows)
        every, back = rp.qpos[rows], rp.trace.c[rows] - (rp.scene.tip_radius + ROD_LENGTH * self.rod) * n
        self._framed = every, (lo, hi, *back)
        floor = float(rp.trace.y[0, 2]) - rp.scene.half_size - 1e-3
        span_lo, span_hi = render.extent(self.model, every)
        table = render.Decor("box", [span_lo[0] - 0.3, span_lo[1] - 0.3, floor - 0.02],
                             [span_hi[0] + 0.3, span_hi[1] + 0.3, floor], TABLE)
        self.decor = (table, render.Decor("box", lo - 1e-3, hi + 1e-3, WORKSPACE))   # 1 mm out: no z-fighting

    def camera(self, aspect=4 / 3) -> render.Camera:
        """The camera for frames of `aspect` (width / height)."""
        n = self._normal(slice(None))
        return render.fit_camera(self.model, self._framed[0], -(n.mean(0) if n.ndim == 2 else n), self._framed[1], aspect)

    def _normal(self, k):
        """The contact normal at row(s) k (a rotating object's turns with it)."""
        n = np.asarray(self.rp.normal, float)
        return n[k] if n.ndim == 2 else n

    def decor_at(self, k) -> list:
        """Row k's decor: the point end-effector's rod behind its tip, the measured force's arrow over the contact."""
        rp, n = self.rp, self._normal(k)
        c, r, out = rp.trace.c[k], rp.scene.tip_radius, []
        if self.rod:
            out.append(render.Decor("capsule", c - r * n, c - (r + ROD_LENGTH) * n, TIP, ROD_RADIUS))
        f = float(np.nan_to_num(rp.trace.force[k]))
        if f > CONTACT_FORCE:
            top = c + (rp.scene.half_size + 0.05) * np.array([0.0, 0.0, 1.0])
            out.append(render.Decor("arrow", top, top + min(ARROW_PER_NEWTON * f, ARROW_MAX) * n, FORCE, 0.01))
        return out


class Renderer:
    """Offscreen frames (height, width, 3) uint8 of a Replay's rows (its Stage). Raises sims.render.GLError
    without an OpenGL context."""

    def __init__(self, rp: Replay, width=640, height=480):
        self.rp, self.stage = rp, Stage(rp)
        self.frames = render.Frames(self.stage.model, width, height, self.stage.camera(width / height), self.stage.decor)

    def frame(self, k) -> np.ndarray:
        return self.frames.frame(self.rp.qpos[k], self.stage.decor_at(k))

    def close(self):
        self.frames.close()


def write_keyframes(path, rp: Replay, width=640, height=480, count=7, title=None, renderer=None) -> list:
    """The keyframe strip PNG at `path`: each frame titled with its moment, time [s] and measured force [N],
    the planned and measured normal force beneath with the keyframes marked. Returns the keyframes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    marks = keyframes(rp, count)
    own = renderer is None
    renderer = renderer or Renderer(rp, width, height)
    try:
        images = [renderer.frame(k) for k, _ in marks]
    finally:
        if own:
            renderer.close()
    t, f = rp.time, rp.trace.force
    fig = plt.figure(figsize=(2.3 * len(marks), 2.3 * len(marks) * height / width / len(marks) + 2.4))
    grid = fig.add_gridspec(2, len(marks), height_ratios=[height / width * 2.3, 1.6])
    for i, ((k, label), img) in enumerate(zip(marks, images)):
        ax = fig.add_subplot(grid[0, i])
        ax.imshow(img)
        ax.set_axis_off()
        ax.set_title(f"{label}\nt = {t[k]:.3f} s, {f[k]:.1f} N" if label else f"t = {t[k]:.3f} s, {f[k]:.1f} N",
                     fontsize=8)
    ax = fig.add_subplot(grid[1, :])
    ax.plot(t, f, color="tab:red", lw=1.2, label="measured")
    if rp.method != "compliance":
        ax.plot(t, rp.planned_force, "k--", lw=1, label="planned")
    for k, _ in marks:
        ax.axvline(t[k], color="gray", lw=0.6, alpha=0.6)
    ax.set(xlabel="time [s]", ylabel="normal force [N]", xlim=(0, t[-1]))
    if f.max() > 5 * max(rp.planned_force.max(), 1.0):
        ax.set_yscale("symlog", linthresh=max(rp.planned_force.max(), 1.0))
        ax.set_ylim(bottom=0)
    ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(title or f"{rp.method} ({rp.scene.robot})", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return marks


def video_rows(rp: Replay, fps=30) -> np.ndarray:
    """The rows shown at fps frames per second of simulated time, real time: t = j / fps from 0 to the end."""
    t_end = len(rp.qpos) * rp.scene.timestep
    frames = int(np.floor(t_end * fps + 1e-9)) + 1
    return np.clip(np.round(np.arange(frames) / fps / rp.scene.timestep).astype(int) - 1, 0, len(rp.qpos) - 1)


def _stamp(img, text):
    from PIL import Image, ImageDraw
    im = Image.fromarray(img)
    ImageDraw.Draw(im).text((4, 2), text, fill=(0, 0, 0))
    return np.asarray(im)


def write_video(path, rp: Replay, width=640, height=480, fps=30, renderer=None) -> int:
    """A real-time video of the replay at `path` (.mp4 through imageio-ffmpeg, .gif through Pillow), each
    frame stamped with its time and measured force. Returns the number of frames."""
    import imageio.v2 as imageio

    ext = os.path.splitext(path)[1].lower()
    if ext not in (".mp4", ".gif"):
        raise scenario.ScenarioError(f"--video {path}: the extension must be .mp4 or .gif")
    own = renderer is None
    renderer = renderer or Renderer(rp, width, height)
    rows = video_rows(rp, fps)
    t, f = rp.time, rp.trace.force
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with warnings.catch_warnings():        # JAX warns of any fork; imageio-ffmpeg's is a fork-exec of ffmpeg
        warnings.filterwarnings("ignore", message="os.fork", category=RuntimeWarning)
        writer = (imageio.get_writer(path, format="FFMPEG", fps=fps, macro_block_size=2) if ext == ".mp4" else
                  imageio.get_writer(path, format="GIF", mode="I", duration=1000.0 / fps, loop=0))
        try:
            for k in rows:
                writer.append_data(_stamp(renderer.frame(k), f"t = {t[k]:.2f} s   {f[k]:.1f} N"))
        finally:
            writer.close()
            if own:
                renderer.close()
    return len(rows)
