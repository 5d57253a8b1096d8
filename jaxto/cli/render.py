"""`jaxto render FILE_OR_NAME [--robot point|arm] [--method aware|agnostic|compliance] [--speed V] [--keyframes OUT.png] [--video OUT.mp4|.gif] [--size W H] [--fps N]`.

Plans the scenario, plays it in MuJoCo's C engine and renders it offscreen (docs/rendering.md): a
strip of keyframes at the moments that matter (approach, first contact, peak force, apart, halted),
each titled with its time and measured force, over the planned and measured force; and a real-time
video. Without --keyframes or --video it writes SCENARIO_METHOD_keyframes.png. Headless, MuJoCo
renders through EGL (MUJOCO_GL=egl). Needs the render extra: pip install ".[render]".
"""
from __future__ import annotations

import importlib.util
import os
import sys

from jaxto.cli.display import GL_FIX
from jaxto.cli.exit_codes import EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, EXIT_OK
from jaxto.problem.scenario import ScenarioError
from sims.robots import NAMES

HELP = "render a plan played in MuJoCo: keyframe strip (PNG) and real-time video (MP4 or GIF)"
EXTRA = 'the render extra is not installed: pip install ".[render]" (imageio, imageio-ffmpeg)'


def replay_arguments(p):
    """The flags that choose the replay (shared with `jaxto view`)."""
    p.add_argument("scenario", metavar="FILE_OR_NAME")
    p.add_argument("--robot", choices=NAMES, default="point",
                   help="point (alias floating): the end-effector body on slide joints; arm: the 7-joint LWR arm")
    p.add_argument("--method", choices=("aware", "agnostic", "compliance"), default="aware",
                   help="the impact-aware plan, the impact-agnostic plan, or compliance-only (K = 10 N/m, no plan)")
    p.add_argument("--speed", type=float, metavar="V", help="the object's initial speed, m/s, planned for "
                                                            "(default: the scenario's)")


def add_arguments(p):
    replay_arguments(p)
    p.add_argument("--keyframes", metavar="OUT.png", help="the keyframe strip (PNG)")
    p.add_argument("--video", metavar="OUT.mp4|OUT.gif", help="the real-time video (MP4 or GIF)")
    p.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"),
                   help="frame size in pixels (default 640 480)")
    p.add_argument("--fps", type=int, default=30, metavar="N", help="video frames per second (default 30)")


def check(args):
    """Bad options as ScenarioError naming the flag, before anything is planned."""
    w, h = args.size
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ScenarioError(f"--size: width and height from 16 to 4096 pixels (got {w} {h})")
    if not 1 <= args.fps <= 240:
        raise ScenarioError(f"--fps: from 1 to 240 (got {args.fps})")
    if args.keyframes and not args.keyframes.lower().endswith(".png"):
        raise ScenarioError(f"--keyframes {args.keyframes}: the extension must be .png")
    if args.video and not args.video.lower().endswith((".mp4", ".gif")):
        raise ScenarioError(f"--video {args.video}: the extension must be .mp4 or .gif")


def missing_extra(video=None):
    """The message when what rendering `video` needs is not importable, else None."""
    need = ["imageio"] + (["imageio_ffmpeg"] if video and video.lower().endswith(".mp4") else [])
    return EXTRA if any(importlib.util.find_spec(m) is None for m in need) else None


def run(args) -> int:
    check(args)
    if missing := missing_extra(args.video):
        print(f"jaxto render: error: {missing}", file=sys.stderr)
        return EXIT_BAD_INPUT
    from jaxto.studies import render
    from sims.render import GLError

    keyframes = args.keyframes or (None if args.video else
                                   f"{os.path.splitext(os.path.basename(args.scenario))[0]}_{args.method}_keyframes.png")
    rp = render.replay(args.scenario, args.robot, args.method, args.speed)
    (w, h), f = args.size, rp.trace.force
    print(f"{args.scenario} ({args.method}, {args.robot}): plan {rp.status or 'none'}; measured peak {f.max():.1f} N, "
          f"planned peak {rp.planned_force.max():.1f} N", flush=True)
    try:
        renderer = render.Renderer(rp, w, h)
    except GLError as e:
        print(f"jaxto render: error: {e}. {GL_FIX}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        if keyframes:
            marks = render.write_keyframes(keyframes, rp, w, h, renderer=renderer, title=f"{args.scenario}: "
                                           f"{args.method}, {args.robot}")
            print(f"wrote {keyframes} ({len(marks)} keyframes)")
        if args.video:
            frames = render.write_video(args.video, rp, w, h, args.fps, renderer=renderer)
            print(f"wrote {args.video} ({frames} frames, {w}x{h}, {args.fps} fps)")
    finally:
        renderer.close()
    return EXIT_OK if rp.status in ("", "converged") else EXIT_NOT_CONVERGED
