"""The defaults a newcomer meets: `experiment` re-plans, `robustness` plays by progress with the
robust formulation (the nominal plan reported beside it); both halt the object in CI-sized runs."""
import json

from jaxto import cli


def _parse(*argv):
    parser, _ = cli._parser()
    return parser.parse_args(list(argv))


def test_the_defaults_are_the_configuration_that_holds():
    ex = _parse("experiment", "halt")
    assert ex.replan == 20.0 and ex.robot == "point"
    assert _parse("experiment", "halt", "--replan", "0").replan == 0.0        # the paper's open loop
    rb = _parse("robustness", "halt")
    assert (rb.playback, rb.robust, rb.robot) == ("progress", "formulation", "point")
    assert _parse("robustness", "halt", "--robot", "floating").robot == "floating"   # the alias
    assert _parse("reproduce", "--out", "x").robot == "point"


def test_experiment_default_replans_and_halts(capsys):
    code = cli.main(["experiment", "halt", "--speed", "0.66", "--engine", "c", "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and out["replan_hz"] == 20.0 and out["plans"] > 1
    assert out["halted"] and not out["contact_lost"]
    assert out["robot"] == "point"


def test_robustness_default_holds_and_reports_the_nominal_plan(capsys):
    code = cli.main(["robustness", "halt", "--samples", "3", "--spread", "0.05", "--engine", "c", "--hold", "0.1",
                     "--json"])
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and (out["playback"], out["robust"]) == ("progress", "formulation")
    assert out["aware"]["success_rate"] == 1.0 and out["aware"]["halted_rate"] == 1.0
    assert "nominal_aware" in out
