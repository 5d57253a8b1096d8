"""What `jaxto reproduce` writes: summary.json, CSV data (the paper's column names), PNG figures, REPORT.md."""
from __future__ import annotations

import os

import numpy as np

from jaxto import figures
from jaxto.studies import paper_sweeps_report


def compliance_figure(out, summary, curves, name="compliance", contact="rigid contact"):
    """{name}.png and {name}_k{K}.csv (time [s], force [N]) per stiffness, in the folder `out`.

    summary: `reproduce.compliance`'s summary (stiffness [N/m], peak_force [N] per run); curves: its
    curves, time (T,) [s] and force (K, T) [N]; contact: the scene's contact, for the title."""
    t, f = curves["time"], curves["force"]
    hit = t[np.argmax(f[0] > 0.1)]
    fig, ax = figures.subplots(figsize=(6, 3.2))
    for k, fk, peak in zip(summary["stiffness"], f, summary["peak_force"]):
        ax.plot((t - hit) * 1e3, fk, label=f"K = {k:g} N/m (peak {peak:.0f} N)")
        figures.write_csv(os.path.join(out, f"{name}_k{k:g}.csv"), {"time": t, "force": fk}, figures.DECIMALS)
    ax.set_xlim(-5, 20)
    ax.set(xlabel="time from impact [ms]", ylabel="contact force [N]", title=f"compliance-only, 20 kg at 0.65 m/s, {contact}")
    ax.grid(alpha=0.3), ax.legend()
    figures.save(fig, os.path.join(out, f"{name}.png"))


def impact_figure(out, summary, curves):
    """aware_vs_agnostic.png and {aware,agnostic}.csv (time [s], force_plan and force_measured [N],
    pos_error [m]) in the folder `out`; summary and curves: `reproduce.aware_vs_agnostic`'s."""
    t = curves["time"]
    fig, ax = figures.subplots(3, 1, figsize=(6.5, 7.5))
    for name, color in (("agnostic", "C3"), ("aware", "C0")):
        c = curves[name]
        ax[0].plot(t, c["pos_error"] * 100, color=color, label=f"impact-{name}")
        figures.write_csv(os.path.join(out, f"{name}.csv"), {"time": t, "force_plan": c["force_plan"],
                          "force_measured": c["force_measured"], "pos_error": c["pos_error"]}, figures.DECIMALS)
    ax[0].set(ylabel="end-effector–object\ndistance [cm]", ylim=(-1, 40))
    for a, name in zip(ax[1:], ("agnostic", "aware")):
        c, s = curves[name], summary[name]
        a.plot(t, c["force_plan"], "k--", label=f"planned (peak {s['planned_peak_force']:.1f} N)")
        a.plot(t, c["force_measured"], color="C3" if name == "agnostic" else "C0",
               label=f"measured (peak {s['measured_peak_force']:.1f} N)")
        a.set(ylabel=f"impact-{name}\nforce [N]")
    ax[-1].set_xlabel("time [s]")
    for a in ax:
        a.grid(alpha=0.3), a.legend(fontsize=8)
    figures.save(fig, os.path.join(out, "aware_vs_agnostic.png"))


def halt_push_figure(out, summary, curves):
    """halt_push.png and halt_push_ws{y_hi}.csv / halt_push_goal{y*}.csv (the plan's time [s] and
    normal force [N]) in the folder `out`; summary and curves: `reproduce.halt_push`'s."""
    plans, nw, t_sim = curves["plans"], curves["nw"], curves["time"]
    fig, ax = figures.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    groups = ((ax[0], plans[:nw], curves["measured"][:nw], summary["halt_push"], "workspace", "y_hi = {:g} m", "halt_push_ws{:g}.csv"),
              (ax[1], plans[nw:], curves["measured"][nw:], summary["halt_push_goal"], "desired_position", "y* = {:g} m", "halt_push_goal{:g}.csv"))
    for a, ps, measured, s, key, label, fname in groups:
        for p, f, v, am, ap in zip(ps, measured, s[key], s["alpha_deformation"], s["alpha_restitution"]):
            t0 = p.contact_start
            line, = a.plot(p.time - t0, p.normal_force, marker=".", ms=3,
                           label=f"{label.format(v)}: α−1 = {am:.2f}, α+1 = {ap:.1f}")
            a.plot(t_sim - t0, f, color=line.get_color(), lw=0.8, alpha=0.6)
            figures.write_csv(os.path.join(out, fname.format(v)), {"time": p.time, "force": p.normal_force},
                              figures.DECIMALS)
        a.set(xlabel="time from first contact [s]")
        a.grid(alpha=0.3), a.legend(fontsize=7)
    ax[0].set(ylabel="force n·f [N] (dots: planned, line: MJX)", title="halt_push, y* = 0.25 m")
    ax[1].set(title="halt_push, workspace up to 1.0 m")
    figures.save(fig, os.path.join(out, "halt_push.png"))


def report_md(out, s):
    """REPORT.md in the folder `out`: the figures and the paper's findings against `s`, the
    summary.json dict of `jaxto reproduce`."""
    c, aw, ag, hp, hg, xc = s["compliance"], s["aware"], s["agnostic"], s["halt_push"], s["halt_push_goal"], s["cross_check"]
    peaks = ", ".join(f"{p:.0f} N (K = {k:g})" for k, p in zip(c["stiffness"], c["peak_force"]))
    ws = ", ".join(f"{a:.2f} ({w:g} m)" for w, a in zip(hp["workspace"], hp["alpha_deformation"]))
    gs = ", ".join(f"{a:.2f} (y* = {g:g} m)" for g, a in zip(hg["desired_position"], hg["alpha_deformation"]))
    cp, ap = s["compliance_paper_contact"], s["aware_paper_contact"]
    peaks_paper = ", ".join(f"{p:.0f} N (K = {k:g})" for k, p in zip(cp["stiffness"], cp["peak_force"]))
    lost = lambda r: "lost contact" if r["contact_lost"] else "kept contact"  # noqa: E731
    halted = lambda r: "halted the object inside the workspace" if r["halted"] else "did not halt the object"  # noqa: E731
    text = f"""# jaxto reproduce

MuJoCo MJX (float32, timestep {s['scene']['timestep'] * 1e3:g} ms, solref {s['scene']['solref'][0]:g} s, end-effector
{s['scene']['ee_mass']:g} kg with a {s['scene']['tip_radius'] * 100:g} cm-radius tip), plans from jaxto. Data: `summary.json`, `*.csv`.

## (a) Compliance-only

![compliance](compliance.png)

The paper found ≈ 680 N (Bullet) whatever the compliance; we measured {peaks}: the impact
force is set by the rigid contact, not by the controller's stiffness.

![compliance, paper contact](compliance_paper_contact.png)

In the contact calibrated to the paper's impact (sims.contact "paper": a critically damped
spring–damper of {cp['contact_stiffness'] / 1e3:.0f} kN/m, solref {cp['solref'][0] * 1e3:.2f} ms) we measured {peaks_paper}.
The impact-aware `halt` plan played in that contact measured {ap['measured_peak_force']:.2f} N against
{ap['planned_peak_force']:.2f} N planned; it {lost(ap)} and {halted(ap)}.

## (b) Impact-agnostic against impact-aware (`halt`)

![aware vs agnostic](aware_vs_agnostic.png)

The paper found the agnostic plan's short impulsive force (≈ 0.15 s) tracked badly and drove
the object away, while the aware plan's ≈ 0.9 s force profile made stable contact. We measured:
impact-agnostic {ag['measured_peak_force']:.1f} N against {ag['planned_peak_force']:.1f} N planned, {lost(ag)} and
{halted(ag)}; impact-aware {aw['measured_peak_force']:.2f} N against {aw['planned_peak_force']:.2f} N planned,
{lost(aw)} and {halted(aw)} (force in contact for {aw['contact_duration']:.2f} s).
MuJoCo's C engine replaying the aware plan agrees with MJX to {xc['max_position_difference'] * 1e3:.3f} mm in position
and {xc['peak_force_relative_difference'] * 100:.2f} % in peak force ({xc['peak_force_c']:.2f} N against {xc['peak_force_mjx']:.2f} N).

## (c) `halt_push`: stiffness per stage

![halt_push](halt_push.png)

The paper found α−1 falling from 7.72 to 2.23 as the workspace grows (and from 2.23 to 1.75 as
the goal moved from 0.8 to 0.4 m), with α+1 at its upper bound 20. We planned α−1 = {ws} at
y* = 0.25 m, and {gs} with the workspace up to 1.0 m; α+1 = {', '.join(f'{a:.1f}' for a in hp['alpha_restitution'] + hg['alpha_restitution'])}.
Played in MJX, the planned peaks {', '.join(f'{p:.1f}' for p in hp['peak_force'] + hg['peak_force'])} N measured
{', '.join(f'{p:.1f}' for p in hp['measured_peak_force'] + hg['measured_peak_force'])} N, and the object was at
{', '.join(f'{p:.3f}' for p in hp['object_position_at_plan_end'] + hg['object_position_at_plan_end'])} m when the plans ended
(goals {', '.join(f'{g:g}' for g in [0.25] * len(hp['workspace']) + hg['desired_position'])} m).

## (d) The paper's halt-push sweeps beside its published α

![paper sweeps](paper_sweeps.png)

The paper's task (`halt_push_paper`) at the paper's points, planned in the canonical formulation
and in the paper variant (docs/formulation.md); planned values, each from the default first guess.

{paper_sweeps_report.table(s['paper_sweeps'])}"""
    with open(os.path.join(out, "REPORT.md"), "w") as fh:
        fh.write(text)


def write_all(out, summary, curves):
    """Create the folder `out` and write the figures, CSV, summary.json and REPORT.md into it.

    summary: the summary.json dict (compliance, compliance_paper_contact, aware, aware_paper_contact,
    agnostic, cross_check, halt_push, halt_push_goal, paper_sweeps, scene); curves: the compliance
    (both contacts), impact, halt_push and paper_sweeps curves of the studies."""
    os.makedirs(out, exist_ok=True)
    compliance_figure(out, summary["compliance"], curves["compliance"])
    compliance_figure(out, summary["compliance_paper_contact"], curves["compliance_paper_contact"],
                      "compliance_paper_contact", "paper contact")
    paper_sweeps_report.figure(out, summary["paper_sweeps"], curves["paper_sweeps"])
    impact_figure(out, summary, curves["impact"])
    halt_push_figure(out, summary, curves["halt_push"])
    figures.write_json(os.path.join(out, "summary.json"), summary)
    report_md(out, summary)
