"""jaxto: impact-aware multi-mode trajectory optimisation in JAX.

The public API.  A scenario (a TOML file or a built-in name) splits into a static `Structure`
and a pytree of task parameters; a planner built once for the structure solves any task of it:

    structure, params = jaxto.load_scenario("halt")
    plan = jaxto.Planner(structure, params).solve(params)         # osqp SQP, hot starts
    sol = jax.jit(jaxto.JitPlanner(structure, params).solve)(params)   # jit / vmap / grad

Importing jaxto turns on JAX's float64 (``jax_enable_x64``): the planner is float64 throughout.
The MuJoCo/MJX rollouts of `sims` run in float32 under a local ``jax.enable_x64(False)``, so they
are unaffected.  The names below load their module on first use (PEP 562), so that a verb of the
`jaxto` command imports only what it needs.
"""
import importlib

import jax

jax.config.update("jax_enable_x64", True)

_EXPORTS = {
    "Planner": ("jaxto.planning.planner", "Planner"), "plan": ("jaxto.planning.planner", "plan"),
    "JitPlanner": ("jaxto.planning.jit_planner", "JitPlanner"), "Solution": ("jaxto.planning.jit_planner", "Solution"),
    "Plan": ("jaxto.planning.plan", "Plan"), "Sweep": ("jaxto.planning.sweep", "Sweep"),
    "Sensitivity": ("jaxto.planning.sensitivity", "Sensitivity"),
    "ScenarioError": ("jaxto.problem.checks", "ScenarioError"),
    "Structure": ("jaxto.problem.phases", "Structure"), "Phase": ("jaxto.problem.phases", "Phase"),
    "BUILTIN": ("jaxto.problem.scenario", "BUILTIN"), "get_path": ("jaxto.problem.scenario", "get_path"),
    "set_path": ("jaxto.problem.scenario", "set_path"), "load_scenario": ("jaxto.problem.scenario", "load"),
    "read_scenario": ("jaxto.problem.scenario", "read"),
    "Result": ("solvers", "Result"), "solve": ("solvers", "solve"),
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    """A public name of jaxto, imported from its module on first use."""
    if name not in _EXPORTS:
        raise AttributeError(f"module 'jaxto' has no attribute {name!r}")
    module, attr = _EXPORTS[name]
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted([*globals(), *_EXPORTS])
