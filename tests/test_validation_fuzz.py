"""Property tests: garbage scenarios never escape as anything but a one-line ScenarioError.

Many examples go through ``scenario.parse`` / ``scenario.load``; a handful through the real
``jaxto plan`` command (run in this process), which must exit 2 with one line on stderr and no traceback.
"""
import contextlib
import copy
import io
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jaxto import cli
from jaxto.problem import scenario

RAW = [scenario.read("halt"), scenario.read("halt_push")]
TEXT = [(scenario.importlib.resources.files("jaxto.scenarios") / f"{n}.toml").read_text()
        for n in ("halt", "halt_push")]
PATHS = ["method", "dimension", "object", "object.mass", "object.half_size", "initial", "initial.velocity",
         "initial.velocity.1", "initial.ee_position", "goal", "goal.velocity", "goal.position", "robot",
         "robot.workspace_lo", "robot.workspace_hi.1", "robot.max_force", "force", "force.desired",
         "force.desired.-1", "force.alpha", "force.alpha.0", "timing.dt", "cost", "cost.force", "phase",
         "phase.0", "phase.1", "phase.0.mode", "phase.1.stage", "phase.1.knots"]
DELETE = object()

scalars = (st.none() | st.booleans() | st.integers() | st.integers(-3, 3) | st.floats()
           | st.floats(-2, 2) | st.text(max_size=8) | st.sampled_from(["free", "contact", "aware", "-1", "1"])
           | st.datetimes())
values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                      max_leaves=8)
paths = st.sampled_from(PATHS) | st.text(max_size=6) | st.sampled_from(PATHS).map(lambda p: p + "x")


def mutate(raw, path, value):
    """raw with the value at dotted path set (or deleted); paths that lead nowhere change nothing."""
    *parents, last = path.split(".")
    node = raw
    for p in parents:
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, list) and p.isdigit() and int(p) < len(node):
            node = node[int(p)]
        else:
            return
    if isinstance(node, list):
        if last.isdigit() and int(last) < len(node):
            node.pop(int(last)) if value is DELETE else node.__setitem__(int(last), value)
    elif isinstance(node, dict):
        node.pop(last, None) if value is DELETE else node.__setitem__(last, value)


def clean_failure(e, prefix=""):
    msg = str(e)
    assert isinstance(e, scenario.ScenarioError), repr(e)
    assert msg.startswith(prefix) and len(msg) > len(prefix) and "\n" not in msg and "\r" not in msg, msg


@settings(max_examples=300, deadline=None)
@given(base=st.sampled_from(RAW), edits=st.lists(st.tuples(paths, values | st.just(DELETE)), min_size=1, max_size=4))
def test_garbage_dicts_parse_or_fail_cleanly(base, edits):
    raw = copy.deepcopy(base)
    for path, value in edits:
        mutate(raw, path, value)
    try:
        structure, params = scenario.parse(raw)
    except Exception as e:          # noqa: BLE001 (the property: nothing but a ScenarioError)
        clean_failure(e)
    else:
        scenario.check_params(params, structure)


toml_literals = (st.sampled_from(["nan", "-inf", "true", '"x"', "[]", "[1, 2]", '["a", 1]', "{a = 1}", "{}",
                                  "1979-05-27", "0x10", "1e400", "-0.0", "9223372036854775807", "[[1]]", "",
                                  '"contact"', "-1", "0", "=", "[", '"""'])
                 | st.integers().map(str) | st.floats(allow_nan=False).map(repr) | st.text(max_size=12))


@st.composite
def garbage_text(draw):
    """Bytes, text, or a built-in scenario with lines replaced, deleted or cut short."""
    kind = draw(st.sampled_from(["bytes", "text", "edit"]))
    if kind == "bytes":
        return draw(st.binary(max_size=200))
    if kind == "text":
        return draw(st.text(max_size=200))
    lines = draw(st.sampled_from(TEXT)).splitlines()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        how = draw(st.sampled_from(["value", "delete", "cut"]))
        if how == "value" and "=" in lines[i]:
            lines[i] = lines[i].split("=")[0] + "= " + draw(toml_literals)
        elif how == "delete":
            del lines[i:i + draw(st.integers(1, 8))]
        elif how == "cut":
            lines = lines[:i]
        if not lines:
            break
    return "\n".join(lines)


def write(data):
    f = tempfile.NamedTemporaryFile(suffix=".toml", delete=False)
    f.write(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    f.close()
    return Path(f.name)


@settings(max_examples=200, deadline=None)
@given(data=garbage_text())
def test_garbage_files_load_or_fail_cleanly(data):
    path = write(data)
    try:
        scenario.load(path)
    except Exception as e:          # noqa: BLE001
        clean_failure(e, f"{path}: ")
    finally:
        path.unlink()


not_a_number = (st.text(max_size=8).map(lambda s: '"' + s.replace("\\", "").replace('"', "") + '"')
                | st.sampled_from(["nan", "inf", "-inf", "true", "{}", '["a"]', "1979-05-27", "[[1]]"]))


@st.composite
def surely_bad(draw):
    """A file no planner may accept: bytes, random text, or a built-in with a value made a non-number."""
    kind = draw(st.sampled_from(["bytes", "text", "value"]))
    if kind != "value":
        return draw(st.binary(max_size=100) if kind == "bytes" else st.text(max_size=100))
    lines = draw(st.sampled_from(TEXT)).splitlines()
    i = draw(st.sampled_from([j for j, line in enumerate(lines) if "=" in line and not line.startswith("#")]))
    lines[i] = lines[i].split("=")[0] + "= " + draw(not_a_number)
    return "\n".join(lines)


@settings(max_examples=5, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(data=surely_bad())
def test_cli_on_garbage_exits_2_with_one_line(data):
    path = write(data)
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(["plan", str(path), "--json"])
    finally:
        path.unlink()
    out, err = out.getvalue(), err.getvalue()
    assert code == 2 and out == "", (code, err)
    assert err.startswith(f"jaxto: error: {path}: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
