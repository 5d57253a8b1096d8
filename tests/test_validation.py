"""Scenario validation: one case per rule, each a mutation of a valid built-in scenario.

Each case asserts the ValueError names the key first (``key: what``) on one line; the file
level adds the file name, the CLI exits 2 with the same line.
"""
import copy
import math

import jax
import jax.numpy as jnp
import pytest

from jaxto import cli
from jaxto.problem import scenario

DELETE = object()
NAN, INF = math.nan, math.inf
RAW = {"halt": scenario.read("halt"), "push": scenario.read("halt_push")}
FREE, DOWN, UP = {"mode": "free", "knots": 10}, {"mode": "contact", "stage": -1, "knots": 20}, \
    {"mode": "contact", "stage": 1, "knots": 20}


def put(raw, path, value):
    """A copy of raw with the value at dotted path (list indices as numbers) set or deleted."""
    out = copy.deepcopy(raw)
    *parents, last = path.split(".")
    node = out
    for p in parents:
        node = node[int(p)] if isinstance(node, list) else node[p]
    if isinstance(node, list):
        last = int(last)
    if value is DELETE:
        del node[last]
    else:
        node[last] = value
    return out


RULES = [   # (scenario, path, value, key named first, words of the message)
    # limits, sizes and weights: positive (weights and friction: not negative)
    ("halt", "object.mass", 0.0, "object.mass", "positive"),
    ("halt", "object.mass", -3.0, "object.mass", "positive"),
    ("halt", "object.half_size", 0.0, "object.half_size", "positive"),
    ("halt", "robot.max_acceleration", -1.0, "robot.max_acceleration", "positive"),
    ("halt", "robot.max_force", 0, "robot.max_force", "positive"),
    ("halt", "robot.velocity_jump", -0.1, "robot.velocity_jump", "not be negative"),
    ("halt", "robot.max_stiffness", 0.0, "robot.max_stiffness", "positive"),
    ("halt", "robot.max_stiffness", -500.0, "robot.max_stiffness", "positive"),
    ("halt", "robot.max_stiffness", INF, "robot.max_stiffness", "finite"),
    ("halt", "robot.max_stiffness", "stiff", "robot.max_stiffness", "number"),
    ("halt", "object.rolling_friction", -0.1, "object.rolling_friction", "not be negative"),
    ("halt", "cost.acceleration", -1e-2, "cost.acceleration", "not be negative"),
    ("halt", "force.desired", 0.0, "force.desired (stage -1)", "positive"),
    # finite numbers only
    ("halt", "object.mass", NAN, "object.mass", "finite"),
    ("halt", "robot.max_force", INF, "robot.max_force", "finite"),
    ("halt", "cost.force", -INF, "cost.force", "finite"),
    ("halt", "initial.velocity", [0.0, NAN, 0.0], "initial.velocity.1", "finite"),
    ("halt", "timing.dt", [0.005, INF], "timing.dt.1", "finite"),
    ("halt", "object.mass", 10**400, "object.mass", "finite"),
    # types
    ("halt", "object.mass", "heavy", "object.mass", "number"),
    ("halt", "object.mass", True, "object.mass", "number"),
    ("halt", "object", 5, "object", "table"),
    ("halt", "initial.velocity", "fast", "initial.velocity", "list of 3"),
    ("halt", "force.alpha", 3.0, "force.alpha", "[low, high]"),
    ("halt", "phase", {"mode": "free"}, "phase", "list"),
    ("halt", "phase.0", 3, "phase[0]", "table"),
    ("halt", "phase.0.knots", 2.5, "phase[0].knots", "integer"),
    ("halt", "dimension", "3", "dimension", "1, 2 or 3"),
    ("halt", "dimension", 4, "dimension", "1, 2 or 3"),
    ("halt", "method", "clever", "method", "aware"),
    ("halt", "phase.0.mode", "flying", "phase[0].mode", "free"),
    ("halt", "phase.0.mode", DELETE, "phase[0].mode", "free"),
    # workspace lo < hi on every axis; the end-effector starts inside it
    ("halt", "robot.workspace_lo", [-0.1, 1.0, -0.1], "robot.workspace_lo.1", "below"),
    ("halt", "robot.workspace_hi", [-0.2, 1.0, 0.1], "robot.workspace_lo.0", "below"),
    ("halt", "initial.ee_position", [0.0, 1.5, 0.0], "initial.ee_position.1", "inside"),
    ("halt", "initial.ee_position", [0.0, 0.5, -0.2], "initial.ee_position.2", "inside"),
    # α and ΔT bounds ordered and positive
    ("halt", "force.alpha", [20.0, 0.5], "force.alpha", "low <= high"),
    ("halt", "timing.dt", [0.2, 0.005], "timing.dt", "low <= high"),
    ("halt", "timing.dt", [0.0, 0.2], "timing.dt.0", "positive"),
    ("halt", "force.alpha", [-1.0, 20.0], "force.alpha.0", "positive"),
    # phases: at least one contact phase; stage -1 before stage +1; knots >= 1
    ("halt", "phase", [FREE], "phase", "contact phase"),
    ("halt", "phase", [], "phase", "non-empty"),
    ("halt", "phase", DELETE, "phase", "missing"),
    ("push", "phase", [FREE, UP, DOWN], "phase[1].stage", "must follow a stage -1"),
    ("push", "phase", [FREE, DOWN, FREE, UP], "phase[3].stage", "must follow a stage -1"),
    ("push", "phase", [FREE, DOWN, UP, DOWN], "phase[3].stage", "cannot follow stage 1"),
    ("halt", "phase.1.stage", 2, "phase[1].stage", "-1 or 1"),
    ("halt", "phase.1.stage", DELETE, "phase[1].stage", "-1 or 1"),
    ("halt", "phase.0.stage", -1, "phase[0].stage", "no stage"),
    ("halt", "phase.0.knots", 0, "phase[0].knots", "integer from 1"),
    ("halt", "phase.1.knots", -3, "phase[1].knots", "integer from 1"),
    ("halt", "phase.1.knots", 10**6, "phase[1].knots", "integer from 1"),
    ("halt", "phase.1.knots", DELETE, "phase[1].knots", "integer from 1"),
    # a goal given
    ("halt", "goal", DELETE, "goal", "missing"),
    ("halt", "goal", {}, "goal", "missing"),
    # the dimension matches every vector
    ("halt", "initial.velocity", [0.0, 0.65], "initial.velocity", "list of 3"),
    ("halt", "dimension", 2, "initial.position", "list of 2"),
    ("push", "goal.position", [0.0, 0.25, 0.0, 1.0], "goal.position", "list of 3"),
    # unknown keys, with the closest valid name
    ("halt", "object.mas", 20.0, "object.mas", "did you mean 'object.mass'?"),
    ("halt", "robt", {}, "robt", "did you mean 'robot'?"),
    ("halt", "phase.0.knot", 10, "phase[0].knot", "did you mean 'phase[0].knots'?"),
    ("halt", "colour", 1, "colour", "unknown key"),
    # required keys; the contact normal
    ("halt", "initial.ee_position", DELETE, "initial.ee_position", "missing"),
    ("halt", "robot.workspace_hi", DELETE, "robot.workspace_hi", "missing"),
    ("halt", "initial", DELETE, "initial.position", "missing"),
    ("halt", "initial.velocity", [0.0, 0.0, 0.0], "initial.velocity", "non-zero"),
    # force.desired by stage: keys are the phases' stages, values positive numbers
    ("push", "force.desired", {"-1": 20.0}, "force.desired", "stage 1"),
    ("halt", "force.desired", {"-1": 20.0, "1": 20.0}, "force.desired.1", "no contact phase"),
    ("push", "force.desired", {"-1": 20.0, "up": 3.0}, "force.desired.up", "no contact phase"),
    ("push", "force.desired", {"-1": -20.0, "1": 20.0}, "force.desired (stage -1)", "positive"),
    ("push", "force.desired", {"-1": "x", "1": 20.0}, "force.desired.-1", "finite"),
]


@pytest.mark.parametrize("name, path, value, key, words", RULES, ids=[f"{r[1]}={r[2]!r}"[:50] for r in RULES])
def test_rule_names_the_key(name, path, value, key, words):
    with pytest.raises(ValueError) as e:
        scenario.parse(put(RAW[name], path, value))
    msg = str(e.value)
    assert isinstance(e.value, scenario.ScenarioError)
    assert msg.startswith(key + ":") and words in msg and "\n" not in msg, msg


@pytest.mark.parametrize("name, path, value", [
    ("halt", "force.alpha", [5.0, 5.0]),                      # low == high fixes α
    ("halt", "force.desired", {"-1": 25.0}),
    ("halt", "method", "agnostic"),
    ("halt", "goal", {"position": [0.0, 0.3, 0.0]}),
    ("push", "phase", [FREE, DOWN, DOWN, UP, FREE]),
    ("halt", "object", {}),                                   # all defaults
    ("halt", "robot.max_stiffness", 5000),
])
def test_valid_variants_pass(name, path, value):
    structure, params = scenario.parse(put(RAW[name], path, value))
    assert structure.n_segments == sum(p.knots for p in structure.phases)


def test_one_dimensional_scenario_passes():
    raw = {"dimension": 1, "initial": {"position": [0.0], "velocity": [0.65], "ee_position": [0.5]},
           "goal": {"velocity": [0.0]}, "robot": {"workspace_lo": [0.2], "workspace_hi": [1.0]},
           "phase": [FREE, DOWN]}
    structure, params = scenario.parse(raw)
    assert structure.dim == 1 and params["robot"]["workspace_hi"].shape == (1,)


def toml_file(tmp_path, text, name="s.toml"):
    f = tmp_path / name
    f.write_text(text) if isinstance(text, str) else f.write_bytes(text)
    return f


HALT_TEXT = (scenario.importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()


@pytest.mark.parametrize("make, words", [
    (lambda d: toml_file(d, HALT_TEXT.replace("mass = 20.0", "mas = 20.0")), "object.mas: unknown key; did you mean"),
    (lambda d: toml_file(d, HALT_TEXT.replace("mass = 20.0", "mass = nan")), "object.mass: expected a finite"),
    (lambda d: toml_file(d, "mass = [1, 2"), "not valid TOML"),
    (lambda d: toml_file(d, b"\x89PNG\r\n\x1a\n\x00\xff"), "not a UTF-8 text file"),
    (lambda d: d, "cannot read"),                                            # a directory
    (lambda d: d / "nothing.toml", "no such file"),
])
def test_file_errors_name_the_file_and_exit_2(tmp_path, capsys, make, words):
    path = make(tmp_path)
    with pytest.raises(ValueError) as e:
        scenario.load(path)
    assert str(e.value).startswith(f"{path}: ") and words in str(e.value)
    assert cli.main(["plan", str(path)]) == 2
    err = capsys.readouterr().err
    assert err == f"jaxto: error: {e.value}\n"                # the same one line as the Python API


PARAM_RULES = [   # (dotted parameter, value, key named first)
    ("object.mass", -1.0, "object.mass"),
    ("robot.max_force", NAN, "robot.max_force"),
    ("robot.workspace_hi.1", 0.3, "initial.ee_position.1"),
    ("robot.workspace_hi.1", 0.1, "robot.workspace_lo.1"),
    ("timing.dt.0", NAN, "timing.dt.0"),
    ("force.alpha.0", 30.0, "force.alpha"),
    ("initial.velocity.1", 0.0, "initial.velocity"),
    ("force.desired", -1.0, "force.desired (stage -1)"),
    ("cost.duration", -1.0, "cost.duration"),
]


@pytest.mark.parametrize("path, value, key", PARAM_RULES)
def test_params_set_in_python_are_checked(path, value, key):
    structure, params = scenario.load("halt")
    with pytest.raises(ValueError, match=r"^" + key.replace("(", r"\(").replace(")", r"\)") + ":"):
        scenario.check_params(scenario.set_path(params, path, value), structure)


def test_params_pytree_shape_and_missing_keys():
    structure, params = scenario.load("halt")
    bad = {**params, "initial": {**params["initial"], "velocity": jnp.zeros(2)}}
    with pytest.raises(ValueError, match=r"^initial\.velocity: expected shape"):
        scenario.check_params(bad, structure)
    bad = {**params, "cost": {k: v for k, v in params["cost"].items() if k != "force"}}
    with pytest.raises(ValueError, match=r"^cost\.force: missing"):
        scenario.check_params(bad, structure)


def test_the_stiffness_limit_is_optional_and_static():
    structure, params = scenario.load("halt")
    assert not structure.stiffness_limit and "max_stiffness" not in params["robot"]
    limited, with_limit = scenario.parse(put(RAW["halt"], "robot.max_stiffness", 5000.0))
    assert limited.stiffness_limit and float(with_limit["robot"]["max_stiffness"]) == 5000.0
    set_structure, set_params = scenario.with_stiffness_limit(structure, params, 5000.0)
    assert set_structure == limited and float(set_params["robot"]["max_stiffness"]) == 5000.0
    with pytest.raises(ValueError, match=r"^robot\.max_stiffness: this planner was built without"):
        scenario.check_params(with_limit, structure)
    with pytest.raises(ValueError, match=r"^robot\.max_stiffness: missing"):
        scenario.check_params(params, limited)
    with pytest.raises(ValueError, match=r"^robot\.max_stiffness: must be positive"):
        scenario.check_params(scenario.set_path(with_limit, "robot.max_stiffness", -1.0), limited)


def test_params_checks_skip_under_tracing():
    structure, params = scenario.load("halt")
    bad = scenario.set_path(params, "object.mass", -1.0)

    def mass(p):
        scenario.check_params(p, structure)
        return p["object"]["mass"] * 2.0
    assert float(jax.jit(mass)(bad)) == -2.0
    assert float(jax.grad(mass)(bad)["object"]["mass"]) == 2.0


def test_planner_solve_checks_params(halt):
    planner, params, _ = halt
    with pytest.raises(ValueError, match=r"^object\.half_size: must be positive"):
        planner.solve(scenario.set_path(params, "object.half_size", 0.0))


@pytest.mark.parametrize("key, hint", [("object.mas", "'object.mass'"), ("robot.workspace_h.1", "'robot.workspace_hi.1'")])
def test_unknown_parameter_paths_suggest_the_closest(key, hint):
    _, params = scenario.load("halt")
    for f in (lambda: scenario.set_path(params, key, 1.0), lambda: scenario.get_path(params, key)):
        with pytest.raises(ValueError, match=rf"^{key}: no such parameter; did you mean {hint}\?"):
            f()
