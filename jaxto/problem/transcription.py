"""Direct transcription of the multi-mode problem (docs/formulation.md).

Decision vector x = [knots (N+1, 7, ν) flattened, ΔT per phase, α per contact stage, and f_d per
contact stage the structure frees (force.desired_range)].  The seven knot quantities are
y, ẏ, c, ċ, c̈, f, ḟ.  Every function here is pure JAX of
(x, params) and vectorised over knots; the knot tables come from the static Structure.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.problem import guess, physics, robust_approach
from jaxto.problem.phases import CONTACT, Structure

FIELDS = ("y", "yd", "c", "cd", "cdd", "f", "fd")
PATTERN_FRICTION = 0.01     # μ_r of the task at which derivative patterns are detected


class Transcription:
    """The NLP of one Structure: objective, eq (= 0), ineq (≤ 0), bounds and a first guess."""

    def __init__(self, structure: Structure):
        self.s = structure
        s = structure
        self.nu = s.dim
        self.n_knot_vars = s.n_knots * len(FIELDS) * s.dim
        self.free_stages = s.free_desired
        self.n_desired = len(self.free_stages)
        self._free_index = np.array([s.force_stages.index(st) for st in self.free_stages], dtype=int)
        self.n = self.n_knot_vars + s.n_phases + len(s.stages) + self.n_desired
        self._free_seg = s.segments("free")
        self._trans_seg = s.segments("transition")
        self._contact_seg = s.segments("contact")
        self._free_knot = s.knots("free")
        self._contact_knot = s.knots("contact")
        self._first_contact = s.knots("first_contact")
        self._handover = s.knots("handover")
        self._in_contact = (s.knot_mode == CONTACT).astype(float)
        self._seg_phase = s.segment_phase
        self.aware = s.method == "aware"

    # --- layout ---------------------------------------------------------------------------
    def unpack(self, x):
        s = self.s
        k = x[: self.n_knot_vars].reshape(s.n_knots, len(FIELDS), self.nu)
        out = {name: k[:, i] for i, name in enumerate(FIELDS)}
        out["dt"] = x[self.n_knot_vars: self.n_knot_vars + s.n_phases]
        out["alpha"] = x[self.n_knot_vars + s.n_phases: self.n - self.n_desired]
        if self.n_desired:
            out["desired"] = x[self.n - self.n_desired:]
        return out

    def pack(self, z):
        knots = jnp.stack([z[name] for name in FIELDS], axis=1).ravel()
        return jnp.concatenate([knots, z["dt"], z["alpha"], *([z["desired"]] if self.n_desired else [])])

    def desired(self, z, params):
        """f_d [N] per force stage (structure.force_stages): the decision variables where freed, else the task's."""
        if not self.n_desired:
            return params["force"]["desired"]
        return params["force"]["desired"].at[self._free_index].set(z["desired"])

    def step_lengths(self, z):
        """h_i of every segment."""
        return z["dt"][self._seg_phase]

    def acceleration(self, z, params):
        return physics.object_acceleration(z["yd"], z["f"], jnp.asarray(self._in_contact), params)

    # --- cost -----------------------------------------------------------------------------
    def objective(self, x, params):
        z = self.unpack(x)
        w = params["cost"]
        h = self.step_lengths(z)
        sq = lambda v: jnp.sum(v**2, axis=-1)
        trap = lambda v: jnp.sum(h / 2 * (sq(v[:-1]) + sq(v[1:])))
        stage_sign = -jnp.asarray(self.s.stages, dtype=float)
        n_p = jnp.asarray([p.knots for p in self.s.phases], dtype=float)
        return (w["alpha"] * jnp.sum(stage_sign * z["alpha"])
                + w["acceleration"] * trap(z["cdd"])
                + w["force"] * trap(z["f"])
                + w["duration"] * jnp.sum(n_p * z["dt"])
                + (w["desired"] * jnp.sum(z["desired"]) if self.n_desired else 0.0))

    # --- equalities -----------------------------------------------------------------------
    def eq(self, x, params):
        return jnp.concatenate([r.ravel() for _, r in self._eq_rows(x, params)])

    def _eq_rows(self, x, params):
        """(group name, residual rows) of every equality group, in the order of eq()."""
        z = self.unpack(x)
        nrm = physics.contact_normal(params)
        h = self.step_lengths(z)[:, None]
        y, yd, c, cd, cdd, f, fd = (z[k] for k in FIELDS)
        a = self.acceleration(z, params)
        rows = [
            # object dynamics, every segment
            ("object dynamics", y[1:] - y[:-1] - h / 2 * (yd[:-1] + yd[1:])),
            ("object dynamics", yd[1:] - yd[:-1] - h / 2 * (a[:-1] + a[1:])),
        ]
        f_d = self.desired(z, params)
        rows += self._motion_and_force_rows(z, h, lambda i, j: f_d[self.s.segment_force_index[i]][:, None] * nrm)
        j = self._contact_knot
        rows += [("contact kinematics", c[j] - physics.contact_point(y[j], params)),
                 ("contact kinematics", cd[j] - yd[j]), ("contact kinematics", cdd[j] - a[j])]
        rows += [("object stops at handover", yd[self._handover])]
        ini = params["initial"]
        rows += [("initial state", r) for r in (y[0] - ini["position"], yd[0] - ini["velocity"],
                                                 c[0] - ini["ee_position"], cd[0] - ini["ee_velocity"])]
        goal = params["goal"]
        if self.s.goal_velocity:
            rows += [("goal velocity", yd[-1] - goal["velocity"])]
        if self.s.goal_position:
            rows += [("goal position", y[-1] - goal["position"])]
        return rows

    def _motion_and_force_rows(self, z, h, desired):
        """End-effector dynamics, the mode transition, the cd-DS (impact-aware) and no force in free
        motion; desired(i, j): the desired force at knots j of the contact segments i."""
        c, cd, cdd, f, fd = (z[k] for k in ("c", "cd", "cdd", "f", "fd"))
        i = self._free_seg
        rows = [("end-effector dynamics", c[i + 1] - c[i] - h[i] / 2 * (cd[i] + cd[i + 1])),
                ("end-effector dynamics", cd[i + 1] - cd[i] - h[i] / 2 * (cdd[i] + cdd[i + 1]))]
        i = self._trans_seg
        rows += [("mode transition", c[i + 1] - c[i] - h[i] * cd[i])]
        if self.aware:
            i = self._contact_seg
            alpha = z["alpha"][self.s.segment_alpha_index[i]]
            phi0 = physics.cdds_rate(f[i], fd[i], alpha, desired(i, i))
            phi1 = physics.cdds_rate(f[i + 1], fd[i + 1], alpha, desired(i, i + 1))
            rows += [("force model", f[i + 1] - f[i] - h[i] / 2 * (fd[i] + fd[i + 1])),
                     ("force model", fd[i + 1] - fd[i] - h[i] / 2 * (phi0 + phi1))]
            rows += [("zero force at first contact", f[self._first_contact]),
                     ("zero force at first contact", fd[self._first_contact])]
        else:
            rows += [("force model", fd)]
        j = self._free_knot
        rows += [("no force in free motion", f[j])]
        rows += [("no force in free motion", fd[j])] if self.aware else []
        return rows

    # --- inequalities ---------------------------------------------------------------------
    def ineq(self, x, params):
        return jnp.concatenate([r.ravel() for _, r in self._ineq_rows(x, params)])

    def _velocity_jump_rows(self, cd, robot):
        """|ċ⁺ − ċ⁻| ≤ robot.velocity_jump at every mode transition, as two row groups ≤ 0."""
        i = self._trans_seg
        jump = cd[i + 1] - cd[i]
        return [("velocity jump", jump - robot["velocity_jump"]), ("velocity jump", -jump - robot["velocity_jump"])]

    def _ineq_rows(self, x, params):
        """(group name, rows ≤ 0) of every inequality group, in the order of ineq()."""
        z = self.unpack(x)
        nrm = physics.contact_normal(params)
        y, c, cd, f = z["y"], z["c"], z["cd"], z["f"]
        rob = params["robot"]
        rows = self._velocity_jump_rows(cd, rob)
        j = self._free_knot
        rows += [("non-penetration", -physics.signed_distance(c[j], y[j], params))]
        j = self._contact_knot
        fn = f[j] @ nrm
        rows += [("pushing force", -fn), ("max force", fn - rob["max_force"] * robust_approach.limit_scale(self.s, params))]
        if self.s.horizon:
            n_p = jnp.asarray([p.knots for p in self.s.phases], dtype=float)
            rows += [("horizon", jnp.sum(n_p * z["dt"])[None] - params["timing"]["horizon"])]
        t = physics.tangents(nrm)
        if t.shape[0]:
            ft = f[j] @ t.T                                          # (k, ν-1)
            signs = jnp.asarray(physics.pyramid_signs(t.shape[0]))          # (2^(ν-1), ν-1)
            rows += [("friction pyramid", ft @ signs.T - physics.MU_CONTACT * fn[:, None])]
        return rows + robust_approach.ineq_rows(self, z, params)

    def row_labels(self, params):
        """Group name of every row of eq and ineq and of every bounded variable (solver option row_labels)."""
        x = jnp.zeros(self.n)

        def names(rows_fn):                     # traced for shapes only (eager evaluation is slow)
            found = []
            shapes = jax.eval_shape(lambda x_: [found.append(k) or r for k, r in rows_fn(x_, params)], x)
            return np.concatenate([np.full(int(np.prod(r.shape)), k, dtype=object) for k, r in zip(found, shapes)])

        s, nu = self.s, self.nu
        knot = np.full((s.n_knots, len(FIELDS), nu), None, dtype=object)
        knot[:, FIELDS.index("c")], knot[:, FIELDS.index("cdd")] = "workspace", "acceleration limit"
        bounds = np.concatenate([knot.ravel(), np.full(s.n_phases, "step length", dtype=object),
                                 np.full(len(s.stages), "stiffness α", dtype=object),
                                 np.full(self.n_desired, "desired force", dtype=object)])
        return {"eq": names(self._eq_rows), "ineq": names(self._ineq_rows), "bounds": bounds}

    # --- bounds and first guess -----------------------------------------------------------
    def bounds(self, params):
        s, nu = self.s, self.nu
        inf = jnp.full((s.n_knots, len(FIELDS), nu), jnp.inf)
        lo, hi = -inf, inf
        rob = params["robot"]
        ci, ai = FIELDS.index("c"), FIELDS.index("cdd")
        amax = rob["max_acceleration"] * robust_approach.limit_scale(s, params)
        lo = lo.at[:, ci].set(rob["workspace_lo"]).at[:, ai].set(-amax)
        hi = hi.at[:, ci].set(rob["workspace_hi"]).at[:, ai].set(amax)
        t, fa = params["timing"]["dt"], physics.alpha_range(s, params)
        na = len(s.stages)
        fr = params["force"]["desired_range"] if self.n_desired else jnp.zeros((0, 2))   # (free stages, 2)
        lower = jnp.concatenate([lo.ravel(), jnp.full(s.n_phases, t[0]), jnp.full(na, fa[0]), fr[:, 0]])
        upper = jnp.concatenate([hi.ravel(), jnp.full(s.n_phases, t[1]), jnp.full(na, fa[1]), fr[:, 1]])
        return lower, upper

    def initial_guess(self, params):
        """The default first guess: contact timed so that halting fits the workspace (jaxto.problem.guess)."""
        if not self.n_desired:
            return self.pack(guess.guess(self, params))
        f_d = guess.desired_start(self.s, params)
        start = {**params, "force": {**params["force"], "desired": f_d}}
        return self.pack({**guess.guess(self, start), "desired": f_d[self._free_index]})

    def coasting_guess(self, params):
        """The object coasting at ẏ_0, the end-effector resting at c_0, ΔT = 0.05 s, α = 5."""
        s = self.s
        ini = params["initial"]
        dt0 = jnp.full(s.n_phases, 0.05)
        t = jnp.concatenate([jnp.zeros(1), jnp.cumsum(dt0[s.segment_phase])])[:, None]
        zeros = jnp.zeros((s.n_knots, self.nu))
        z = {"y": ini["position"] + t * ini["velocity"], "yd": zeros + ini["velocity"],
             "c": zeros + ini["ee_position"], "cd": zeros, "cdd": zeros, "f": zeros, "fd": zeros,
             "dt": dt0, "alpha": jnp.full(len(s.stages), 5.0), "desired": params["force"]["desired"][self._free_index]}
        return self.pack(z)

    def pattern_params(self, params):
        """params where derivative patterns are detected: with the rolling friction on when the
        structure allows friction, since at μ_r = 0 the friction's derivatives (∂a/∂ẏ, ∂/∂ΔT in
        free motion) vanish and a pattern found there drops them; μ_r = 0 for a frictionless one."""
        obj = params["object"]
        mu = PATTERN_FRICTION if self.s.friction else 0.0
        return {**params, "object": {**obj, "rolling_friction": jnp.full_like(obj["rolling_friction"], mu)}}

    def typical_scale(self, params):
        """Typical magnitude of each variable, for the solver's variable scaling."""
        s, nu = self.s, self.nu
        v0 = jnp.linalg.norm(params["initial"]["velocity"])
        fmag = jnp.max(params["force"]["desired"]) if s.force_stages else 1.0
        amax = params["robot"]["max_acceleration"]
        per = jnp.stack([1.0, v0, 1.0, v0, amax, fmag, 10.0 * fmag])
        knots = jnp.broadcast_to(per[None, :, None], (s.n_knots, len(FIELDS), nu)).ravel()
        return jnp.concatenate([knots, jnp.full(s.n_phases, 0.05), jnp.full(len(s.stages), 5.0),
                                jnp.full(self.n_desired, fmag)])
