import jax
import pytest

from jaxto.cli.display import choose_gl

jax.config.update("jax_enable_x64", True)
choose_gl()          # headless, MuJoCo renders through EGL: set before any test imports mujoco


@pytest.fixture(scope="session")
def halt():
    from jaxto.planning.planner import Planner
    planner, params = Planner.from_scenario("halt")
    return planner, params, planner.solve(params)


@pytest.fixture(scope="session")
def halt_friction():
    """`halt`'s planner built to take rolling friction too: (planner, frictionless params)."""
    from jaxto.planning.planner import Planner
    from jaxto.problem import scenario
    structure, params = scenario.load("halt")
    return Planner(scenario.with_friction(structure), params), params


@pytest.fixture(scope="session")
def halt_push():
    from jaxto.planning.planner import Planner
    return Planner.from_scenario("halt_push")


@pytest.fixture(scope="session")
def agnostic_plan():
    """The impact-agnostic `halt`: (plan, params)."""
    from jaxto.studies import baselines
    return baselines.agnostic_plan("halt")


@pytest.fixture(scope="session")
def paper_sweeps_ci():
    """`paper_sweeps.sweeps` at CI size: the paper variant at workspaces 0.5, 0.2, 0.1 m (y* = 0.8 m)
    and desired positions 0.8, 0.6, 0.4 m (w = 0.5 m), the canonical formulation at 0.5, 0.2 m and
    0.8, 0.6 m (its infeasible 0.1 m and slow 0.4 m tasks left out): (summary, curves)."""
    from jaxto.studies import paper_sweeps
    paper = paper_sweeps.sweeps(workspaces=(0.5, 0.2, 0.1), positions=(0.8, 0.6, 0.4), variants=("paper",))
    canonical = paper_sweeps.sweeps(workspaces=(0.5, 0.2), positions=(0.8, 0.6), variants=("canonical",))
    return {**canonical[0], **paper[0]}, {**canonical[1], **paper[1]}
