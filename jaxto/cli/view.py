"""`jaxto view FILE_OR_NAME [--robot point|arm] [--method aware|agnostic|compliance] [--speed V]`.

The replay that `jaxto render` draws, in MuJoCo's interactive viewer (a desktop display needed):
space pauses and resumes, R or backspace restarts, closing the window ends. Without a display it
exits 2 and suggests `jaxto render`.
"""
from __future__ import annotations

import sys

from jaxto.cli.display import has_display
from jaxto.cli.exit_codes import EXIT_BAD_INPUT, EXIT_OK
from jaxto.cli.render import replay_arguments

HELP = "replay a plan played in MuJoCo in its interactive viewer (needs a display)"
NO_DISPLAY = ("jaxto view: no display (DISPLAY and WAYLAND_DISPLAY are unset): the interactive viewer needs a "
              "desktop; render offscreen instead: jaxto render {scenario} --video OUT.mp4")
FAILED = ("jaxto view: error: the viewer did not start ({error}): it needs a desktop display with OpenGL; "
          "render offscreen instead: jaxto render {scenario} --video OUT.mp4")


def add_arguments(p):
    replay_arguments(p)


def run(args) -> int:
    if not has_display():
        print(NO_DISPLAY.format(scenario=args.scenario), file=sys.stderr)
        return EXIT_BAD_INPUT
    from jaxto.studies import render, viewer

    try:
        viewer.open_display()
        rp = render.replay(args.scenario, args.robot, args.method, args.speed)
        viewer.watch(rp)
    except viewer.ViewerError as e:
        print(FAILED.format(error=e, scenario=args.scenario), file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK
