"""`jaxto reproduce`: the studies on small sweeps and short holds write the summary.json contract, figures, CSV."""
import json
import subprocess
import sys

import numpy as np

from jaxto.studies import reproduce, reproduce_report


def test_studies_write_the_contract(halt, agnostic_plan, paper_sweeps_ci, tmp_path):
    _, params, aware = halt
    sim = reproduce.Sim(params)
    summary, curves = {}, {}
    summary["compliance"], curves["compliance"] = reproduce.compliance(sim, params, duration=0.8)
    paper_sim = reproduce.Sim(params, contact="paper")
    summary["compliance_paper_contact"], curves["compliance_paper_contact"], summary["aware_paper_contact"] = \
        reproduce.paper_contact(paper_sim, aware, params, hold=0.1, duration=0.8)
    impact, curves["impact"] = reproduce.aware_vs_agnostic(sim, aware, params, hold=0.1, agnostic=agnostic_plan)
    summary["cross_check"] = impact.pop("cross_check")
    summary.update(impact)
    hp, curves["halt_push"] = reproduce.halt_push(sim, workspaces=(1.0, 0.9), goals=(0.25, 0.35), hold=0.1)
    summary.update(hp)
    summary["paper_sweeps"], curves["paper_sweeps"] = paper_sweeps_ci
    summary["scene"] = {"timestep": sim.scene.timestep, "solref": list(sim.scene.solref),
                        "ee_mass": sim.scene.ee_mass, "tip_radius": sim.scene.tip_radius}
    reproduce_report.write_all(str(tmp_path), summary, curves)

    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["compliance"]["stiffness"] == [10, 100, 1000] and len(s["compliance"]["peak_force"]) == 3
    for name in ("aware", "agnostic"):
        assert {"planned_peak_force", "measured_peak_force", "contact_lost", "halted", "contact_duration"} <= set(s[name])
    assert {"workspace", "alpha_deformation", "alpha_restitution", "contact_duration", "peak_force"} <= set(s["halt_push"])
    assert {"desired_position", "alpha_deformation", "alpha_restitution", "peak_force"} <= set(s["halt_push_goal"])
    # what the studies must show
    assert min(s["compliance"]["peak_force"]) >= 10 * s["aware"]["measured_peak_force"]
    # the contact calibrated to the paper's impact: ≈ 680 N whatever K, and the aware plan still tracked there
    assert s["compliance_paper_contact"]["stiffness"] == [10, 100, 1000]
    assert np.all(np.abs(np.array(s["compliance_paper_contact"]["peak_force"]) - 680.0) <= 0.2 * 680.0)
    ap = s["aware_paper_contact"]
    assert abs(ap["measured_peak_force"] - ap["planned_peak_force"]) <= 0.1 * ap["planned_peak_force"]
    assert not ap["contact_lost"] and ap["halted"]
    assert s["scene"]["solref"] == [0.002, 1.0] and s["compliance_paper_contact"]["solref"][0] > 0.002
    assert not s["aware"]["contact_lost"] and s["aware"]["halted"]
    assert abs(s["aware"]["measured_peak_force"] - s["aware"]["planned_peak_force"]) <= 0.25 * s["aware"]["planned_peak_force"]
    assert s["agnostic"]["contact_lost"] or s["agnostic"]["measured_peak_force"] > 1.25 * s["agnostic"]["planned_peak_force"]
    assert s["cross_check"]["max_position_difference"] <= 1e-3 and s["cross_check"]["peak_force_relative_difference"] <= 0.05
    assert s["halt_push"]["workspace"] == [0.9, 1.0]
    assert np.all(np.diff(s["halt_push"]["alpha_deformation"]) < 0)
    assert np.allclose(s["halt_push"]["alpha_restitution"] + s["halt_push_goal"]["alpha_restitution"], 20.0)
    assert s["paper_sweeps"]["paper"]["workspace"]["published_alpha_deformation"][0] == 2.23
    for f in ("compliance.png", "compliance_paper_contact.png", "aware_vs_agnostic.png", "halt_push.png",
              "paper_sweeps.png", "REPORT.md"):
        assert (tmp_path / f).stat().st_size > 1000
    assert "| w = 0.5 m | 2.23 |" in (tmp_path / "REPORT.md").read_text()
    assert (tmp_path / "paper_sweeps.csv").read_text().splitlines()[0] == (
        "variant,sweep,value,published_alpha_deformation,alpha_deformation,alpha_restitution,peak_force,"
        "contact_duration,status")
    assert (tmp_path / "aware.csv").read_text().splitlines()[0] == "time,force_plan,force_measured,pos_error"
    assert (tmp_path / "compliance_k10.csv").read_text().splitlines()[0] == "time,force"
    assert (tmp_path / "halt_push_ws0.9.csv").read_text().splitlines()[0] == "time,force"


def test_reproduce_refuses_a_file_as_out_folder(tmp_path):
    f = tmp_path / "x"
    f.write_text("")
    r = subprocess.run([sys.executable, "-m", "jaxto", "reproduce", "--out", str(f)], capture_output=True, text=True)
    assert r.returncode == 2 and "--out" in r.stderr and "Traceback" not in r.stderr
