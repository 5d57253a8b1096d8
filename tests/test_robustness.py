"""Robustness to velocity-estimation error: the playbacks, the JSON contract, the report, bad arguments."""
import numpy as np
import pytest

from jaxto import cli
from jaxto.studies import baselines, criteria, robustness, scenes
from sims import controller, metrics
from sims.point import c_engine


@pytest.fixture(scope="module")
def study(halt, agnostic_plan):
    planner, params, _ = halt
    return robustness.Study("halt", "c", "progress", "none", hold=0.1, bar=False,
                            planned=(planner, params, agnostic_plan[0]))


@pytest.fixture(scope="module")
def small(study):
    return study.run(3, 0.05)


def play(study, scale, playback):
    plan = study.plan(0.0)
    sc = study.rollouts.scene
    ref = scenes.reference(plan, sc, study.steps([plan], 0.1))
    tr = c_engine.run_one(sc, ref, *scenes.initial_state(sc, study.params, scale), playback)
    m = metrics.evaluate(tr, sc.timestep, plan.normal, sc.half_size, *scenes.workspace(study.params))
    return criteria.outcome(m, criteria.FORCE_FACTOR * plan.peak_force), tr


def test_progress_playback_absorbs_a_5_percent_error_the_timed_one_does_not(study):
    for scale in (0.95, 1.05):
        timed, _ = play(study, scale, "time")
        progress, tr = play(study, scale, "progress")
        assert not timed["success"] and timed["peak_force"] > 3 * study.plan(0.0).peak_force
        assert progress["success"], (scale, progress)
        # the time-scaled plan: force × s², s = true / planned speed
        np.testing.assert_allclose(progress["peak_force"], scale**2 * study.plan(0.0).peak_force, rtol=0.05)


def test_time_playback_of_a_clock_reproduces_the_reference_rows(study):
    plan = study.plan(0.0)
    sc = study.rollouts.scene
    ref = scenes.reference(plan, sc, 400)
    clock = controller.start_clock(np, 3)
    for k in (0, 17, 399):
        row = controller.row_at(np, ref, clock, k * sc.timestep, sc.timestep)
        np.testing.assert_allclose(row.c, ref.c[k], atol=1e-6)
        np.testing.assert_allclose(row.fn, ref.fn[k], atol=1e-6)
    fast = clock._replace(rate=np.asarray(1.1))
    row = controller.row_at(np, ref, fast, 100 * sc.timestep, sc.timestep)
    np.testing.assert_allclose(row.c, ref.c[110], atol=1e-6)
    np.testing.assert_allclose(row.cd, 1.1 * ref.cd[110], rtol=1e-5, atol=1e-7)
    hit = controller.latch(np, "trigger", ref, clock, 0.05, ref.c[100] + 0.01, 5.0, sc.timestep)
    assert hit.latched and hit.t0 == 0.05 and np.isclose(hit.tau0, plan.contact_start)


def test_json_contract_and_rates(small):
    summary, rows = small
    for key in ("samples", "spread", "rollouts_per_second"):
        assert key in summary
    assert summary["samples"] == 3 and summary["spread"] == 0.05 and summary["rollouts_per_second"] > 0
    for m in baselines.METHODS:
        s = summary[m]
        for k in ("success_rate", "contact_lost_rate", "halted_rate"):
            assert 0.0 <= s[k] <= 1.0
        assert s["peak_force"]["p50"] <= s["peak_force"]["p95"] <= s["peak_force"]["max"]
        assert len(rows[m]["success"]) == 3
        assert not np.any(rows[m]["success"] & rows[m]["diverged"])
    assert summary["aware"]["success_rate"] == 1.0           # progress playback, ±5 %
    assert summary["compliance"]["success_rate"] == 0.0       # hundreds of newtons
    assert summary["compliance"]["peak_force"]["p50"] > 10 * summary["aware"]["peak_force"]["max"]


def test_report_writes_csv_and_figures(small, tmp_path):
    from jaxto.studies.robustness_report import write_all
    summary, rows = small
    write_all(tmp_path, [summary, summary], [rows, rows])
    for name in ("rollouts.csv", "spreads.csv", "summary.json", "epsilon.png", "spread.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert len((tmp_path / "rollouts.csv").read_text().splitlines()) == 1 + 2 * 3 * 3


@pytest.mark.parametrize("argv", [["--spread", "1.5"], ["--samples", "0"], ["--candidates", "1"]])
def test_bad_arguments_exit_2_before_planning(argv, capsys):
    assert cli.main(["robustness", "halt", *argv]) == 2
    assert "error" in capsys.readouterr().err
