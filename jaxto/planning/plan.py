"""A solved plan: time grid, knot trajectories, α and the stiffness/damping they imply, and its export."""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from jaxto import figures
from jaxto.problem import physics
from jaxto.problem.phases import CONTACT, Structure
from jaxto.problem.rigid_transcription import RigidTranscription


@dataclasses.dataclass
class Plan:
    """One solved task: the solver's outcome and the knot trajectories (SI units: s, m, m/s, N)."""

    structure: Structure
    status: str
    objective: float
    iterations: int
    time: np.ndarray              # (N+1,) knot times [s]
    traj: dict                    # field → (N+1, ν): y, yd, c, cd, cdd, f, fd
    dt: np.ndarray                # (phases,) knot spacing per phase [s]
    alpha: dict                   # stage → α [1/s]
    normal: np.ndarray            # (ν,) contact normal n
    mass: float                   # the object's mass [kg]
    constraint_violation: float = float("nan")
    kkt_residual: float = float("nan")
    solve_seconds: float = float("nan")
    x: np.ndarray | None = None   # the decision vector, to warm-start a neighbouring task
    info: dict = dataclasses.field(default_factory=dict)   # the solver's (e.g. "blocking" when not converged)
    normals: np.ndarray | None = None   # (N+1, ν) push direction per knot (a rigid body's rotates); None: n
    desired: dict = dataclasses.field(default_factory=dict)  # stage → f_d [N]: the task's, or the chosen where free

    # --- derived quantities ---------------------------------------------------------------
    @property
    def in_contact(self) -> np.ndarray:
        """(N+1,) bool: the knot is in a contact phase."""
        return self.structure.knot_mode == CONTACT

    @property
    def normal_force(self) -> np.ndarray:
        """(N+1,) n·f per knot [N] (a rigid body's n rotates: `normals`)."""
        if self.normals is not None:
            return np.sum(self.traj["f"] * self.normals, axis=-1)
        return self.traj["f"] @ self.normal

    @property
    def contact_duration(self) -> float:
        """Total time of the contact phases [s]."""
        return float(sum(p.knots * h for p, h in zip(self.structure.phases, self.dt) if p.mode == CONTACT))

    @property
    def contact_start(self) -> float:
        """Time of the first contact knot [s]."""
        return float(self.time[np.argmax(self.in_contact)])

    @property
    def peak_force(self) -> float:
        """max n·f over the knots [N]."""
        return float(np.max(self.normal_force))

    @property
    def impulse(self) -> float:
        """∫ n·f dt, trapezoidal on the knots (the quadrature of the dynamics)."""
        fn, h = self.normal_force, np.diff(self.time)
        return float(np.sum(h / 2 * (fn[:-1] + fn[1:])))

    @property
    def stiffness(self) -> np.ndarray:
        """K at each knot: M α² of the knot's stage in contact, NaN in free motion (or without α)."""
        out = np.full(len(self.time), np.nan)
        for stage, a in self.alpha.items():
            out[self.in_contact & (self.structure.knot_stage == stage)] = self.mass * a**2
        return out

    @property
    def damping(self) -> np.ndarray:
        """(N+1,) B = 2 √(M K) per knot [N s/m], NaN where K is."""
        return 2.0 * np.sqrt(self.mass * self.stiffness)

    def summary(self) -> dict:
        """The JSON object of `jaxto plan --json` (less "file"): status, objective, α, K [N/m] per stage,
        contact start and duration [s], peak force [N], impulse [N s], iterations and residuals, and f_d [N]
        per stage (desired_force: the task's, or the plan's choice where force.desired_range frees it)."""
        return {"status": self.status, "objective": self.objective,
                "alpha": {str(k): v for k, v in self.alpha.items()},
                "stiffness": {str(k): self.mass * v**2 for k, v in self.alpha.items()},
                "contact_start": self.contact_start, "contact_duration": self.contact_duration,
                "peak_force": self.peak_force, "impulse": self.impulse, "iterations": self.iterations,
                "constraint_violation": self.constraint_violation, "kkt_residual": self.kkt_residual,
                "solve_seconds": self.solve_seconds, "desired_force": {str(k): v for k, v in self.desired.items()}}

    # --- export ---------------------------------------------------------------------------
    def columns(self) -> dict:
        """Name → (N+1,) knot column: time, each trajectory component ("y_0", ...), mode, stage,
        force_normal, stiffness and damping."""
        cols = {"time": self.time}
        for name in self.traj:
            for j in range(self.traj[name].shape[1]):
                cols[f"{name}_{j}"] = self.traj[name][:, j]
        cols.update(mode=self.structure.knot_mode, stage=self.structure.knot_stage,
                    force_normal=self.normal_force, stiffness=self.stiffness, damping=self.damping)
        return cols

    def to_json(self) -> str:
        """`summary` with the phases' dt and every knot column (`columns`) as lists, as JSON text."""
        d = self.summary()
        d["dt"] = list(map(float, self.dt))
        d["knots"] = {k: np.asarray(v).tolist() for k, v in self.columns().items()}
        return json.dumps(d, allow_nan=True)

    def to_csv(self) -> str:
        """The knot columns (`columns`) as CSV text, values unrounded."""
        return figures.csv_text(self.columns())

    def save(self, path: str):
        """Write the plan as .json (`to_json`), .csv (`to_csv`) or .npz (dt, alpha, stages and the
        columns) by the file's extension; another extension raises ValueError."""
        if path.endswith((".json", ".csv")):
            with open(path, "w") as fh:
                fh.write(self.to_json() if path.endswith(".json") else self.to_csv())
        elif path.endswith(".npz"):
            np.savez(path, dt=self.dt, alpha=np.array(list(self.alpha.values())),
                     stages=np.array(list(self.alpha.keys())), **self.columns())
        else:
            raise ValueError(f"--save {path}: the extension must be .json, .csv or .npz")

    def resample(self, rate_hz: float) -> dict:
        """The plan on a uniform grid at rate_hz (linear interpolation of knots), for a controller."""
        t = np.arange(0.0, self.time[-1] + 1e-12, 1.0 / rate_hz)
        out = {"time": t}
        for name in ("c", "cd", "cdd", "f", "y", "yd"):
            v = self.traj[name]
            out[name] = np.stack([np.interp(t, self.time, v[:, j]) for j in range(v.shape[1])], axis=1)
        seg = np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(self.time) - 1)
        out["stiffness"] = self.stiffness[seg]
        out["damping"] = self.damping[seg]
        out["in_contact"] = self.in_contact[seg]
        return out


def to_plan(structure: Structure, tr, res, params) -> Plan:
    """The Plan of a solver Result `res` of the transcription `tr` of `structure`, for the task `params`."""
    z = {k: np.asarray(v) for k, v in tr.unpack(np.asarray(res.x)).items()}
    s = structure
    t = np.concatenate([[0.0], np.cumsum(z["dt"][s.segment_phase])])
    return Plan(structure=s, status=res.status, objective=res.objective, iterations=res.iterations,
                time=t, dt=z["dt"],
                traj={k: v for k, v in z.items() if k not in ("dt", "alpha", "beta", "s", "desired")},
                alpha={st: float(a) for st, a in zip(s.stages, z["alpha"])},
                normal=physics.direction_against(np.asarray(params["initial"]["velocity"], float)),
                normals=_normals(tr, res, params), mass=float(np.asarray(params["object"]["mass"])),
                constraint_violation=res.constraint_violation, kkt_residual=res.kkt_residual,
                x=np.asarray(res.x), info=dict(res.info), desired=_desired(s, z, params))


def _desired(s, z, params):
    """stage → f_d [N]: the task's, replaced by the decision variables of the stages the structure frees."""
    f = dict(zip(s.force_stages, np.asarray(params["force"]["desired"], float).reshape(-1).tolist()))
    f.update(zip(s.free_desired, np.asarray(z.get("desired", ()), float).tolist()))
    return f


def _normals(tr, res, params):
    """Per-knot push direction of a rigid body's plan (None when it is the fixed n)."""
    if not isinstance(tr, RigidTranscription):
        return None
    return np.asarray(tr.normals(np.asarray(res.x), params))
