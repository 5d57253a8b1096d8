"""jaxto: impact-aware multi-mode trajectory optimisation in JAX.

The public API.  A scenario (a TOML file or a built-in name) splits into a static `Structure`
and a pytree of task parameters; a planner built once for the structure solves any task of it:

    structure, params = jaxto.load_scenario("halt")
    plan = jaxto.Planner(structure, params).solve(params)         # osqp SQP, hot starts
    sol = jax.jit(jaxto.JitPlanner(structure, params).solve)(params)   # jit / vmap / grad

Importing jaxto turns on JAX's float64 (``jax_enable_x64``, through `solvers`): the planner is
float64 throughout. The MuJoCo/MJX rollouts of `sims` run in float32 under a local
``jax.enable_x64(False)``, so they are unaffected.
"""
from jaxto.planning.jit_planner import JitPlanner, Solution
from jaxto.planning.plan import Plan
from jaxto.planning.planner import Planner, plan
from jaxto.planning.sensitivity import Sensitivity
from jaxto.planning.sweep import Sweep
from jaxto.problem.checks import ScenarioError
from jaxto.problem.phases import Phase, Structure
from jaxto.problem.scenario import BUILTIN, get_path, set_path
from jaxto.problem.scenario import load as load_scenario
from jaxto.problem.scenario import read as read_scenario
from solvers import Result, solve

__all__ = ["Planner", "JitPlanner", "Solution", "Plan", "plan", "Sweep", "Sensitivity", "load_scenario",
           "read_scenario", "ScenarioError", "Structure", "Phase", "BUILTIN", "get_path", "set_path",
           "Result", "solve"]
