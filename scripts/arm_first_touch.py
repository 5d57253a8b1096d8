"""Where the first touch's closing speed and force come from, on the arm against the point end-effector (JSON).

    PYTHONPATH=. python scripts/arm_first_touch.py [--robot arm point] [--speed 0.66] [--out FILE]

For each robot and speed, the experiment's pipeline (C engine, `touch` playback, contact latched on the
contact force) in four modes: σ = 0 and σ = 1 mm, open loop and re-planning at 20 Hz, each giving its
first touch (jaxto.studies.first_touch: the closing speed v, its estimate / plan / streaming / tracking
parts, the force) and:

- `force_per_speed` [N per m/s]: the first touch's force over v, against the impact law of the stiff
  contact, F ≈ 2 d μ v / τ (solref τ, impedance d = solimp's d0, μ = m M / (m + M) the reduced mass of
  the tip's apparent mass m along n and the object's M): `reduced_mass` and `predicted_force`;
- `spike_ms`: how long the first touch's force stays above half its peak, against the control period;
- on the arm, `apparent_mass` at the touch (sims.arm.scene.ArmScene.apparent_mass) and its share
  without the joints' armature (the rotors' reflected inertia), `ik`: the joint rows' error against the
  Cartesian reference they were solved for (position and velocity, the largest over the run), and
  `tracking_at_control_period`: the tracking part at the touch when the re-planning run's final
  reference is replayed with the controller at 5, 1 and 0.5 ms (the torques held between ticks).

The joints have no damping or friction in the model (sims.arm.lwr.DAMPING), so nothing drags on the tip.
Takes about 1 min per pipeline run on the 2-core CPU.
"""
from __future__ import annotations

import argparse
import json

import mujoco
import numpy as np

import sims.arm.controller as arm_controller
from jaxto.studies import experiment, first_touch
from jaxto.studies.pipeline import LATCH, PLAYBACK, Member
from sims import contact, controller, engines
from sims.arm import lwr
from sims.arm.stepping import ArmCStepper

MODES = {"sigma0_open_loop": (0.0, 0.0), "sigma0_replan": (0.0, 20.0),
         "sigma1mm_open_loop": (1e-3, 0.0), "sigma1mm_replan": (1e-3, 20.0)}
PERIODS = (0.005, 0.001, 0.0005)


def _ik_error(sc, ref):
    """Largest |FK(q) − c| [m] and |J(q) q̇ − ċ| [m/s] of the joint rows against the Cartesian rows."""
    n = np.asarray(ref.normal, np.float64)
    rows = np.arange(0, len(ref.fn), 10)
    q, qd = np.asarray(ref.q, np.float64)[rows], np.asarray(ref.qd, np.float64)[rows]
    m = engines.model(sc)
    d = mujoco.MjData(m)
    jac = np.zeros((3, m.nv))
    pos, vel = [], []
    for qi, qdi, ci, cdi in zip(q, qd, np.asarray(ref.c, np.float64)[rows], np.asarray(ref.cd, np.float64)[rows]):
        d.qpos[lwr.NQ_OBJECT:] = qi
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jac, None, m.site("ft").id)
        pos.append(np.linalg.norm(d.site_xpos[m.site("ft").id] + sc.tip_radius * n - ci))
        vel.append(np.linalg.norm(jac[:, lwr.NQ_OBJECT:] @ qdi - cdi))
    return {"position_m": float(max(pos)), "velocity_m_s": float(max(vel))}


def _spike(force, k, dt):
    """How long [ms] the force stays above half its peak within first_touch.TOUCH_WINDOW of step k."""
    w = force[k:k + int(round(first_touch.TOUCH_WINDOW / dt))]
    return float(np.count_nonzero(w > 0.5 * w.max()) * dt * 1e3)


def _replay(sc, ref, q0, v0, u, steps):
    """The tracking part [m/s] at the touch with the reference replayed at each control period."""
    out = {}
    dt = sc.timestep
    for period in PERIODS:
        arm_controller.CONTROL_PERIOD = period          # ticks() reads it: the torques held this long
        try:
            tr = ArmCStepper(sc, q0[None], v0[None], playback=PLAYBACK, latch=LATCH).advance([ref], steps)
        finally:
            arm_controller.CONTROL_PERIOD = PERIODS[0]
        hit = np.flatnonzero(tr.force[0] > controller.CONTACT_FORCE)
        if not len(hit):
            out[f"{period * 1e3:g}ms"] = None
            continue
        k = max(int(hit[0]) - 1, 0)
        row = controller.row_at(np, ref, controller.start_clock(np, 3), (k + 1) * dt, dt, coast=True)
        out[f"{period * 1e3:g}ms"] = {"tracking_speed": float(u @ (row.cd - tr.cd[0, k])),
                                       "force": float(tr.force[0, k:k + 20].max())}
    return out


def measure(robot, speed):
    ex = experiment.Experiment("halt", robot=robot, engine="c")
    pipe, sc = ex.pipeline(), ex.scene
    u, n, dt = pipe.u, -pipe.u, sc.timestep
    result = {}
    for name, (noise, replan) in MODES.items():
        out = pipe.run([Member("aware", 0.0, replan > 0)], speed, noise, replan, 0)
        touch = first_touch.breakdown(out, 0, u, dt, PLAYBACK, LATCH)
        m = ex.evaluate(out)
        row = {"peak_force": float(out.trace.force[0].max()), "planned_peak_force": out.plans[0][-1][1].peak_force,
               "contact_lost": bool(m["contact_lost"][0]), "halted": bool(m["halted"][0]), "first_touch": touch}
        if touch is not None:
            k = int(round(touch["time"] / dt))
            c = np.asarray(out.trace.c[0, k], np.float64)
            m, links = ((sc.apparent_mass(c, n), sc.apparent_mass(c, n, armature=False)) if robot == "arm"
                        else (sc.ee_mass, sc.ee_mass))
            mu = m * sc.object_mass / (m + sc.object_mass)
            v = touch["closing_speed"]
            row.update({"apparent_mass": m, "apparent_mass_without_armature": links, "reduced_mass": mu,
                        "force_per_speed": touch["force"] / v if v > 0 else None,
                        "predicted_force": 2 * contact.SOLIMP[0] * mu * v / sc.solref[0],
                        "spike_ms": _spike(np.nan_to_num(out.trace.force[0]), k, dt)})
        if robot == "arm":
            row["ik"] = _ik_error(sc, out.refs[0])
            if name == "sigma1mm_replan" and touch is not None:
                q0, v0 = pipe.start_state(speed)
                row["tracking_at_control_period"] = _replay(sc, out.refs[0], q0, v0, u, k + 40)
        result[name] = row
    result["solref"] = list(sc.solref)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", nargs="+", default=["arm", "point"])
    ap.add_argument("--speed", type=float, nargs="+", default=[0.66])
    ap.add_argument("--out")
    a = ap.parse_args()
    report = {"control_period_s": arm_controller.CONTROL_PERIOD, "joint_damping": lwr.DAMPING,
              "armature": lwr.ARMATURE, "solimp_d0": contact.SOLIMP[0]}
    for robot in a.robot:
        report[robot] = {str(s): measure(robot, s) for s in a.speed}
    text = json.dumps(report, indent=1)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
