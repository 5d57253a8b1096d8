"""Start-up of the `jaxto` command in fresh processes, against CasADi + IPOPT doing the same work.

    python scripts/bench_startup.py [--repeat 3] [--files 40] [--json]
    python scripts/bench_startup.py --breakdown [--json]

Side by side, each a fresh process timed from start to exit (median of --repeat; the empty-cache
runs once each, every one in a new empty cache folder):
  * `jaxto plan halt` with the cache (JAX's and jaxto's builds, docs/startup.md) warm and empty;
  * `jaxto plan` over --files generated scenario files of halt's structure (other speeds and
    masses), warm, and how much longer it takes than one file;
  * a second `Planner` of a known structure built in the same process (milliseconds);
  * the same start-up for halt_push, `jaxto sweep` and `jaxto sensitivity`;
  * scripts/casadi_peer.py on halt and halt_push (import, build, solve, print).
Targets (docs/benchmarks.md): `jaxto plan halt` ≤ 2 s warm, ≤ 8 s empty; the files ≤ 2 s beyond one
file; the second Planner ≤ 50 ms.  `--breakdown`: where the seconds of a fresh `jaxto plan halt`
go, phase by phase (imports, scenario, build, first solve; in the build: JAX's tracing, lowering
and XLA compilation, the patterns, the store), with the cache empty and then warm.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "jaxto" / "scenarios"
SECOND_PLANNER = """
import json, time
from jaxto.cli import enable_compilation_cache
enable_compilation_cache()
from jaxto.planning.planner import Planner
from jaxto.problem import scenario
structure, params = scenario.load("halt")
Planner(structure, params).solve(params)
other = scenario.set_path(params, "object.mass", 25.0)
t0 = time.perf_counter()
planner = Planner(structure, other)
built = time.perf_counter() - t0
plan = planner.solve(other)
print(json.dumps({"build_ms": 1e3 * built, "status": plan.status}))
"""

BREAKDOWN = """
import time
T0 = time.perf_counter()
import collections, functools, json
import jax
phases = {"import jax": time.perf_counter() - T0}
events = collections.defaultdict(float)
jax.monitoring.register_event_duration_secs_listener(lambda n, d, **k: events.__setitem__(n, events[n] + d))
t = time.perf_counter()
from jaxto.cli import enable_compilation_cache
from jaxto.planning import builds, planner, store
from jaxto.problem import scenario
from solvers import nlp
phases["import jaxto (beyond jax)"] = time.perf_counter() - t
enable_compilation_cache()
inner = collections.defaultdict(float)
def timed(owner, name, label):
    f = getattr(owner, name)
    @functools.wraps(f)
    def g(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            inner[label] += time.perf_counter() - t
    setattr(owner, name, g)
timed(nlp.Kernels, "_detect", "build: patterns (read off the jaxpr)")
timed(store, "compile_whole", "build: compiling the kernels and start")
timed(store, "load", "build: store read and checksums")
timed(store, "executable", "build: store executables loaded")
timed(store, "save", "build: store written")
t = time.perf_counter(); structure, params = scenario.load("halt"); phases["scenario read and checked"] = time.perf_counter() - t
t = time.perf_counter(); p = planner.Planner(structure, params); phases["planner build"] = time.perf_counter() - t
built = dict(events)
t = time.perf_counter(); plan = p.solve(params); phases["first solve"] = time.perf_counter() - t
phases["total"] = time.perf_counter() - T0
for k, e in (("tracing", "/jax/core/compile/jaxpr_trace_duration"), ("lowering", "/jax/core/compile/jaxpr_to_mlir_module_duration"),
             ("XLA compilation", "/jax/core/compile/backend_compile_duration")):
    phases[f"build: {k}"] = built.get(e, 0.0)
    phases[f"first solve: {k}"] = events.get(e, 0.0) - built.get(e, 0.0)
phases.update(inner)
print(json.dumps(phases))
"""


def breakdown():
    """The phases of a fresh `halt` plan, cache empty then warm (medians of three warm runs)."""
    base = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    with tempfile.TemporaryDirectory() as tmp:
        env = {**base, "JAXTO_CACHE_DIR": tmp}
        runs = [json.loads(timed([sys.executable, "-c", BREAKDOWN], env)[2].strip().splitlines()[-1]) for _ in range(4)]
    warm = {k: statistics.median(r.get(k, 0.0) for r in runs[1:]) for k in runs[1]}
    return {"empty": runs[0], "warm": warm, "date": time.strftime("%Y-%m-%d")}


def timed(cmd, env, repeat=1):
    """(median wall seconds, median CPU seconds, last stdout) of `repeat` runs of cmd."""
    walls, cpus, out = [], [], ""
    for _ in range(repeat):
        before = os.times()
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT)
        walls.append(time.perf_counter() - t0)
        after = os.times()
        cpus.append(after.children_user - before.children_user + after.children_system - before.children_system)
        if r.returncode not in (0, 1):
            raise RuntimeError(f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr[-2000:]}")
        out = r.stdout
    return statistics.median(walls), statistics.median(cpus), out


def jaxto(*args):
    return [sys.executable, "-m", "jaxto", *args]


def scenario_files(folder, n):
    """n TOML files of halt's structure: speeds 0.5–0.8 m/s, masses 15–25 kg."""
    text = (SCENARIOS / "halt.toml").read_text()
    paths = []
    for i in range(n):
        v, m = 0.5 + 0.3 * i / max(n - 1, 1), 15.0 + 10.0 * ((i * 7) % n) / max(n - 1, 1)
        body = text.replace("velocity = [0.0, 0.65, 0.0]", f"velocity = [0.0, {v:.4f}, 0.0]")
        body = body.replace("mass = 20.0", f"mass = {m:.3f}")
        p = Path(folder) / f"task{i:02d}.toml"
        p.write_text(body)
        paths.append(str(p))
    return paths


def measure(repeat, n_files):
    base = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        warm = {**base, "JAXTO_CACHE_DIR": str(Path(tmp) / "warm")}

        def empty():
            return {**base, "JAXTO_CACHE_DIR": tempfile.mkdtemp(dir=tmp)}

        cases = {"plan halt": jaxto("plan", "halt", "--json"), "plan halt_push": jaxto("plan", "halt_push", "--json"),
                 "sweep halt": jaxto("sweep", "halt", "--param", "initial.velocity.1", "--values", "0.55:0.75:4", "--json"),
                 "sensitivity halt": jaxto("sensitivity", "halt", "--param", "initial.velocity.1", "--json")}
        for name, cmd in cases.items():
            rows[f"{name}, cache empty"] = timed(cmd, empty())[:2]
            timed(cmd, warm)                                   # fills the warm cache
            rows[f"{name}, cache warm"] = timed(cmd, warm, repeat)[:2]
        files = scenario_files(tmp, n_files)
        timed(jaxto("plan", *files[:1], "--json"), warm)
        rows[f"plan {n_files} files, cache warm"] = timed(jaxto("plan", *files, "--json"), warm, repeat)[:2]
        _, _, out = timed([sys.executable, "-c", SECOND_PLANNER], warm)
        second = json.loads(out.strip().splitlines()[-1])
        peer = {}
        for name in ("halt", "halt_push"):
            peer[name] = timed([sys.executable, str(ROOT / "scripts" / "casadi_peer.py"), str(SCENARIOS / f"{name}.toml"),
                                "--repeat", "1"], base, repeat)[:2]
    one = rows["plan halt, cache warm"][0]
    return {"rows": {k: {"wall_s": w, "cpu_s": c} for k, (w, c) in rows.items()},
            "files_beyond_one_s": rows[f"plan {n_files} files, cache warm"][0] - one,
            "second_planner_ms": second["build_ms"],
            "casadi": {k: {"wall_s": w, "cpu_s": c} for k, (w, c) in peer.items()},
            "ratios": {"plan halt warm / casadi halt": one / peer["halt"][0],
                       "plan halt empty / casadi halt": rows["plan halt, cache empty"][0] / peer["halt"][0],
                       "plan halt_push warm / casadi halt_push": rows["plan halt_push, cache warm"][0] / peer["halt_push"][0]},
            "repeat": repeat, "files": n_files, "date": time.strftime("%Y-%m-%d"), "cpus": os.cpu_count()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per warm case (median)")
    ap.add_argument("--files", type=int, default=40, help="scenario files of one structure for `jaxto plan`")
    ap.add_argument("--breakdown", action="store_true", help="the phases of one fresh `jaxto plan halt`")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if a.breakdown:
        r = breakdown()
        if a.json:
            print(json.dumps(r))
            return
        print(f"{'phase':<44}{'cache empty s':>15}{'cache warm s':>14}")
        for k in dict.fromkeys([*r["empty"], *r["warm"]]):
            print(f"{k:<44}{r['empty'].get(k, 0.0):>15.3f}{r['warm'].get(k, 0.0):>14.3f}")
        return
    r = measure(a.repeat, a.files)
    if a.json:
        print(json.dumps(r))
        return
    print(f"{'case':<40}{'wall s':>9}{'cpu s':>9}")
    for k, v in r["rows"].items():
        print(f"{k:<40}{v['wall_s']:>9.2f}{v['cpu_s']:>9.2f}")
    for k, v in r["casadi"].items():
        print(f"{'casadi + ipopt ' + k:<40}{v['wall_s']:>9.2f}{v['cpu_s']:>9.2f}")
    print(f"{a.files} files beyond one: {r['files_beyond_one_s']:.2f} s; second Planner: {r['second_planner_ms']:.1f} ms")
    for k, v in r["ratios"].items():
        print(f"{k}: {v:.1f}x")


if __name__ == "__main__":
    main()
