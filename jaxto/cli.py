"""The `jaxto` command: one sub-command per module of `jaxto.commands`."""
from __future__ import annotations

import argparse
import importlib
import sys

from .commands import VERBS
from .commands._common import EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, EXIT_OK  # noqa: F401 (re-exported)
from .scenario import ScenarioError


def _parser():
    p = argparse.ArgumentParser(prog="jaxto", description="Impact-aware multi-mode trajectory optimisation.")
    sub = p.add_subparsers(dest="verb", required=True)
    modules = {}
    for verb in VERBS:
        mod = importlib.import_module(f".commands.{verb}", __package__)
        mod.add_arguments(sub.add_parser(verb, help=mod.HELP, description=mod.__doc__))
        modules[verb] = mod
    return p, modules


def main(argv=None) -> int:
    parser, modules = _parser()
    args = parser.parse_args(argv)
    try:
        return modules[args.verb].run(args)
    except ScenarioError as e:
        print(f"jaxto: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
