"""The `jaxto` command: one sub-command per verb module of `jaxto.cli`."""
from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

from jaxto.cli.display import choose_gl
from jaxto.cli.exit_codes import EXIT_BAD_INPUT, EXIT_NOT_CONVERGED, EXIT_OK  # noqa: F401 (re-exported)
from jaxto.cli.verbs import VERBS
from jaxto.planning import store
from jaxto.problem.scenario import ScenarioError


def _parser():
    p = argparse.ArgumentParser(prog="jaxto", description="Impact-aware multi-mode trajectory optimisation.")
    sub = p.add_subparsers(dest="verb", required=True)
    modules = {}
    for verb in VERBS:
        mod = importlib.import_module(f".{verb}", __package__)
        mod.add_arguments(sub.add_parser(verb, help=mod.HELP, description=mod.__doc__))
        modules[verb] = mod
    return p, modules


def enable_compilation_cache():
    """JAX's persistent compilation cache in a user cache folder, and jaxto's structure builds in its
    ``builds`` sub-folder (`jaxto.planning.store`), so a second `jaxto` call neither traces nor
    compiles again.  ``JAXTO_CACHE_DIR`` moves both; ``JAXTO_CACHE_DIR=off`` disables both."""
    where = os.environ.get("JAXTO_CACHE_DIR")
    if where == "off":
        store.configure(None)
        return None
    if not where:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        where = str(Path(base) / "jaxto" / "jax")
    import jax

    jax.config.update("jax_compilation_cache_dir", where)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    store.configure(Path(where) / "builds")
    return where


def main(argv=None) -> int:
    """Run the command line `argv` (default sys.argv[1:]); returns the exit code (a bad flag: 2, argparse's)."""
    parser, modules = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:               # --help (0) or a bad flag (2, argparse's message on stderr)
        return e.code
    choose_gl()                       # before mujoco is imported: headless, MuJoCo renders through EGL
    enable_compilation_cache()
    try:
        return modules[args.verb].run(args)
    except ScenarioError as e:
        print(f"jaxto: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
