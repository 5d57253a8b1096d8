"""The `jaxto plan` command: JSON contract, exit codes, clear errors on bad input."""
import json
import os
import subprocess
import sys

import pytest

from jaxto.problem import scenario


def run(*args):
    return subprocess.run([sys.executable, "-m", "jaxto", *args], capture_output=True, text=True, timeout=600)


def test_plan_json_lines_and_exports(tmp_path):
    out = tmp_path / "plan.csv"
    r = run("plan", "halt", "--json", "--repeat", "1", "--save", str(out), "--plot", str(tmp_path / "p.png"))
    assert r.returncode == 0, r.stderr
    rec = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("file", "status", "objective", "alpha", "contact_duration", "peak_force", "impulse",
                "iterations", "solve_seconds"):
        assert key in rec
    assert rec["status"] == "converged" and abs(rec["objective"] - 2.49636) < 1e-4
    assert set(rec["alpha"]) == {"-1"}
    header = out.read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "force_normal" in header and "stiffness" in header
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_bad_input_exits_2_naming_the_key(tmp_path):
    raw = (scenario.importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(raw.replace("mass = 20.0", "mass = -3.0"))
    r = run("plan", str(bad))
    assert r.returncode == 2
    assert "object.mass" in r.stderr and "Traceback" not in r.stderr
    r = run("plan", str(tmp_path / "missing.toml"))
    assert r.returncode == 2 and "missing.toml" in r.stderr


def test_not_converged_exits_1(tmp_path):
    raw = (scenario.importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()
    # halting 20 kg at 0.65 m/s with at most 1 N of force within 0.8 m cannot be done
    f = tmp_path / "hopeless.toml"
    f.write_text(raw.replace("max_force = 200.0", "max_force = 1.0"))
    r = run("plan", str(f), "--json")
    assert r.returncode == 1
    assert json.loads(r.stdout)["status"] != "converged"


@pytest.mark.parametrize("edit, key", [
    (("dimension = 3", "dimension = 4"), "dimension"),
    (("velocity = [0.0, 0.65, 0.0]", "velocity = [0.0, 0.0, 0.0]"), "initial.velocity"),
    (("ee_position = [0.0, 0.5, 0.0]", "ee_position = [0.0, 1.5, 0.0]"), "initial.ee_position"),
    (("alpha = [0.5, 20.0]", "alpha = [20.0, 0.5]"), "force.alpha"),
    (("knots = 10", "knots = 0"), "phase[0].knots"),
    (('method = "aware"', 'method = "clever"'), "method"),
    (("[object]", "colour = 1\n[object]"), "colour"),
])
def test_validation_names_the_key(edit, key):
    raw = (scenario.importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()
    import tomllib
    with pytest.raises(scenario.ScenarioError, match=key.replace("[", r"\[").replace("]", r"\]")):
        scenario.parse(tomllib.loads(raw.replace(*edit)))


def test_max_iterations_is_reported_and_exits_1():
    r = run("plan", "halt", "--json", "--max-iterations", "2")
    assert r.returncode == 1, r.stderr
    rec = json.loads(r.stdout)
    assert rec["status"] == "max_iterations" and rec["iterations"] == 2


class _Plan:
    def __init__(self, status):
        self.status, self.solve_seconds = status, 0.0

    def summary(self):
        return {"status": self.status, "solve_seconds": self.solve_seconds}


@pytest.mark.parametrize("statuses, code", [
    (["converged"], 0), (["infeasible"], 1), (["max_iterations"], 1), (["failed"], 1),
    (["converged", "failed", "converged"], 1), (["converged", "converged"], 0),
])
def test_exit_code_follows_the_statuses_and_json_is_printed(monkeypatch, capsys, statuses, code):
    """The mapping status -> exit code, with the solver replaced by one returning the given statuses."""
    from jaxto import cli
    from jaxto.planning.planner import Planner
    it = iter(statuses)
    solver = type("Solver", (), {"solve": lambda self, params: _Plan(next(it))})
    monkeypatch.setattr(Planner, "from_scenario", classmethod(lambda cls, src, options=None: (solver(), None)))
    assert cli.main(["plan", *["halt"] * len(statuses), "--json"]) == code
    recs = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["status"] for r in recs] == statuses and all(r["file"] == "halt" for r in recs)


def test_absurd_values_give_clean_json_and_exit_1(tmp_path):
    raw = (scenario.importlib.resources.files("jaxto.scenarios") / "halt.toml").read_text()
    bad = tmp_path / "huge.toml"
    bad.write_text(raw.replace("half_size = 0.1", "half_size = 1e200"))
    r = run("plan", str(bad), "--json")
    assert r.returncode == 1, r.stderr[-1000:]
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1                              # nothing but the JSON line on stdout
    assert json.loads(lines[0])["status"] != "converged"
    assert "Traceback" not in r.stderr


def test_plan_imports_no_simulation_nor_figures_nor_optax_and_prints_no_notice(tmp_path):
    code = ("import sys; from jaxto.cli import main; main(['plan', 'halt', '--json']); "
            "print([m for m in ('mujoco', 'matplotlib', 'optax') if m in sys.modules])")
    env = {**os.environ, "JAXTO_CACHE_DIR": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "[]"
    assert "Warning" not in r.stderr and "Failed to import" not in r.stdout + r.stderr
