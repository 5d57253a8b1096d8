"""`jaxto sweep`: one jitted vmapped call (or, on a CPU by default, the osqp planner task after task), its JSON
contract, the compilation cache, bad input."""
import json
import os
import subprocess
import sys

import pytest

from jaxto import cli
from jaxto.planning.sweep import parse_values
from jaxto.problem import scenario


def run(*args, cache):
    env = {**os.environ, "JAXTO_CACHE_DIR": str(cache)}
    return subprocess.run([sys.executable, "-m", "jaxto", *args], capture_output=True, text=True,
                          timeout=900, env=env)


def test_sweep_json_matches_one_by_one_osqp_solves(tmp_path, halt):
    cache = tmp_path / "cache"
    png = tmp_path / "sweep.png"
    r = run("sweep", "halt", "--param", "initial.velocity.1", "--values", "0.55:0.75:2", "--json",
            "--lanes", "2", "--plot", str(png), cache=cache)         # vmapped, QPs by the IPM
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    for key in ("values", "status", "objective", "alpha", "contact_duration", "peak_force", "seconds", "devices"):
        assert key in out
    assert out["values"] == [0.55, 0.75] and out["status"] == ["converged"] * 2
    planner, params, _ = halt
    for i, v in enumerate(out["values"]):
        ref = planner.solve(scenario.set_path(params, "initial.velocity.1", v))
        assert abs(out["objective"][i] - ref.objective) <= 1e-6 * abs(ref.objective)
        assert abs(out["alpha"]["-1"][i] - ref.alpha[-1]) <= 1e-5
        assert abs(out["contact_duration"][i] - ref.contact_duration) <= 1e-5
    assert out["alpha"]["-1"][1] > out["alpha"]["-1"][0]          # a faster object: a stiffer halt
    assert png.stat().st_size > 1000
    assert any(cache.iterdir())                                   # the persistent compilation cache


def test_sweep_on_a_cpu_by_default_loops_the_osqp_planner(tmp_path, halt):
    """No --lanes on a CPU: the osqp planner task after task (faster there than the batch), same JSON."""
    r = run("sweep", "halt", "--param", "initial.velocity.1", "--values", "0.55:0.75:2", "--json", cache=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    out = json.loads(r.stdout.strip().splitlines()[-1])
    assert out["status"] == ["converged"] * 2 and out["devices"]
    planner, params, _ = halt
    for i, v in enumerate(out["values"]):
        ref = planner.solve(scenario.set_path(params, "initial.velocity.1", v))
        assert abs(out["objective"][i] - ref.objective) <= 1e-9 * abs(ref.objective)
        assert abs(out["peak_force"][i] - ref.peak_force) <= 1e-6


def _main(capsys, *args):
    """`jaxto ARGS` in this process: (exit code, stderr)."""
    code = cli.main(list(args))
    return code, capsys.readouterr().err


def test_sweep_bad_input_exits_2(capsys):
    code, err = _main(capsys, "sweep", "halt", "--param", "object.mas", "--values", "1:2:2")
    assert code == 2 and "object.mass" in err and "Traceback" not in err
    code, err = _main(capsys, "sweep", "halt", "--param", "object.mass", "--values", "1:2")
    assert code == 2 and "START:STOP:COUNT" in err
    code, err = _main(capsys, "sweep", "halt", "--param", "object.mass", "--values=-1:2:2")
    assert code == 2 and "object.mass" in err


def test_parse_values():
    assert list(parse_values("0:1:3")) == [0.0, 0.5, 1.0]
    with pytest.raises(ValueError):
        parse_values("0:1:0")


def test_sweep_bad_lanes_exits_2(capsys):
    code, err = _main(capsys, "sweep", "halt", "--param", "object.mass", "--values", "1:2:2", "--lanes", "-1")
    assert code == 2 and "--lanes" in err and "Traceback" not in err
