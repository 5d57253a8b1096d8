"""The watchdog of the SQP's line search: full steps kept only where they beat the saved point's merit."""
import types

import numpy as np

from solvers import line_search
from solvers.sqp import SQP


def _sqp():
    return types.SimpleNamespace(l1=SQP.l1, o={"armijo": 1e-4}, lo=np.full(2, -np.inf), hi=np.full(2, np.inf))


def _point(z, f, ce):
    return dict(z=np.asarray(z, float), nu=10.0, it=0, d={"f": f, "ce": np.asarray(ce, float), "ci": np.zeros(0),
                                                          "g": np.array([1.0, 0.0])})


def _search(st, cut, sol):
    """The line search's outcome at st that cut the step sol to `cut` (its merit model at ν = st["nu"])."""
    d, nu = st["d"], st["nu"]
    c1 = SQP.l1(d["ce"], d["ci"])
    return line_search.Search(cut, (st["z"] + sol.x, 1.0, None), d["f"] + nu * c1, float(d["g"] @ sol.x) - nu * c1)


def test_the_watchdog_takes_the_full_step_and_keeps_a_path_that_lowers_the_merit():
    sqp, w = _sqp(), line_search.Watchdog()
    st = _point([0.0, 0.0], 1.0, [0.5])                  # merit 1 + 10 * 0.5 = 6
    sol = types.SimpleNamespace(x=np.array([-1.0, 2.0]))
    z, t, _ = w.start(st, _search(st, (np.array([-0.01, 0.02]), 1 / 64), sol), sol)
    assert t == 1.0 and np.allclose(z, [-1.0, 2.0]) and w.active
    st.update(_point(z, 0.0, [0.1]))                    # merit 1 < 6 + 1e-4 * (−1 − 5)
    assert w.check(sqp, st) == "kept" and not w.active


def test_the_watchdog_returns_to_the_saved_point_and_its_cut_step_when_no_full_step_helps():
    sqp, w = _sqp(), line_search.Watchdog()
    st = _point([0.0, 0.0], 1.0, [0.5])
    saved = dict(st)
    cut = (np.array([-0.01, 0.02]), 1 / 64)
    sol = types.SimpleNamespace(x=np.array([-1.0, 2.0]))
    w.start(st, _search(st, cut, sol), sol)
    verdicts = []
    for k in range(line_search.WATCH + 1):              # every full step leads to a higher merit
        st.update(_point([k, k], 5.0, [3.0]), it=k + 1)
        verdicts.append(w.check(sqp, st))
    assert verdicts == ["go on"] * line_search.WATCH + ["back"]
    found, step = w.back(st)
    assert found is cut and step is sol and not w.active
    assert st["it"] == line_search.WATCH + 1            # the iterations go on counting
    assert all(st[k] is saved[k] for k in ("z", "d", "nu"))
