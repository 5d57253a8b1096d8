"""Direct transcription with the rotating object (object.model = "rigid"): the paper's full object dynamics.

Per knot the translational fields of `Transcription` (y, ẏ, c, ċ, c̈, f, ḟ) and the object's
orientation θ and angular velocity ω (`jaxto.problem.body`), all on the same trapezoidal scheme; after
ΔT and α, per contact stage the tangential share β of the desired force (f_d,l = f_d (n + β t),
|β| ≤ μ_c: an off-centre push needs friction to steer the torque; β = 0 through the centre),
and the contact point's surface parameter s when the task leaves it to the planner.

The contact point g_pt = y + R(θ) p_b(s) rides on the rotating surface (`jaxto.problem.surfaces`):
in contact c = g_pt, ċ = ẏ + ω × r, c̈ = a + ω̇ × r + ω × (ω × r) with r = R p_b; the push
direction n = R n_b(s) rotates with it, and with it the unilateral and friction constraints
and the cd-DS's desired force f_d n.  The contact torque is r × f.  Free knots keep d ≥ 0 with
the shape's signed distance.  The cost is `Transcription`'s, so that a contact through the
centre (no torque, θ = ω = 0) has the translational optimum.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.problem import body, guess, physics, surfaces
from jaxto.problem.transcription import FIELDS, Transcription


class RigidTranscription(Transcription):
    """The NLP of a Structure whose `body` is set."""

    def __init__(self, structure):
        super().__init__(structure)
        s, nu = structure, structure.dim
        self.body = s.body
        self.r = s.body.rot_dim(nu)
        self.fields = (*FIELDS, "th", "om")
        self.widths = (nu,) * len(FIELDS) + (self.r, self.r)
        self.knot_block = sum(self.widths)
        self.n_knot_vars = s.n_knots * self.knot_block
        self.n_s = int(s.body.free_contact)
        self.n_beta = len(s.stages) * (nu - 1)
        self.n = self.n_knot_vars + s.n_phases + len(s.stages) + self.n_beta + self.n_s
        # one compilation each instead of many small eager ones (they are called once per Planner)
        self.initial_guess = jax.jit(self.initial_guess)
        self.typical_scale = jax.jit(self.typical_scale)
        self.normals = jax.jit(self.normals)

    # --- layout ---------------------------------------------------------------------------
    def unpack(self, x):
        s = self.s
        k = x[: self.n_knot_vars].reshape(s.n_knots, self.knot_block)
        cut = np.cumsum((0,) + self.widths)
        out = {name: k[:, cut[i]:cut[i + 1]] for i, name in enumerate(self.fields)}
        g = x[self.n_knot_vars:]
        out["dt"], out["alpha"] = g[: s.n_phases], g[s.n_phases: s.n_phases + len(s.stages)]
        k0 = s.n_phases + len(s.stages)
        out["beta"] = g[k0: k0 + self.n_beta].reshape(len(s.stages), self.nu - 1)
        out["s"] = g[k0 + self.n_beta:]
        return out

    def pack(self, z):
        knots = jnp.concatenate([z[name] for name in self.fields], axis=1).ravel()
        return jnp.concatenate([knots, z["dt"], z["alpha"], z["beta"].ravel(), z["s"][: self.n_s]])

    # --- the rotating object ----------------------------------------------------------------
    def contact_parameter(self, z, params):
        cp = params["object"]["contact_point"]
        return z["s"][0] if self.n_s else cp[0]

    def kinematics(self, z, params):
        """Per knot: R, the lever r = R p_b, the push direction n = R n_b, a, ω_w, ω̇_w, and the body torque."""
        obj = params["object"]
        p_b, n_b = surfaces.surface_point(self.body.shape, self.contact_parameter(z, params), obj, self.nu)
        R = jax.vmap(body.rotation)(z["th"])
        lever = R @ p_b
        f = z["f"] * jnp.asarray(self._in_contact)[:, None]
        torque_b = body.cross(jnp.broadcast_to(p_b, f.shape), jnp.einsum("kji,kj->ki", R, f))
        omd = body.angular_acceleration(z["om"], torque_b, obj["inertia"])
        world = (lambda v: v) if self.r == 1 else (lambda v: jnp.einsum("kij,kj->ki", R, v))
        return {"R": R, "lever": lever, "normal": R @ n_b, "n_b": n_b, "a": self.acceleration(z, params),
                "tangents": jnp.einsum("kij,tj->kti", R, physics.tangents(n_b)),          # (k, ν-1, ν)
                "om_w": world(z["om"]), "omd_w": world(omd), "omd": omd}

    def normals(self, x, params):
        """The push direction n = R n_b per knot of a solution x."""
        return self.kinematics(self.unpack(x), params)["normal"]

    def normal_force(self, z, params):
        return jnp.sum(z["f"] * self.kinematics(z, params)["normal"], axis=-1)

    # --- equalities -----------------------------------------------------------------------
    def _eq_rows(self, x, params):
        z = self.unpack(x)
        kin = self.kinematics(z, params)
        nrm, a = kin["normal"], kin["a"]
        h = self.step_lengths(z)[:, None]
        y, yd, c, cd, cdd, f, fd, th, om = (z[k] for k in self.fields)
        thd = jax.vmap(body.angle_rates)(th, om)
        trap = lambda q, qd: q[1:] - q[:-1] - h / 2 * (qd[:-1] + qd[1:])  # noqa: E731
        rows = [("object dynamics", trap(y, yd)), ("object dynamics", trap(yd, a)),
                ("object rotation", trap(th, thd)), ("object rotation", trap(om, kin["omd"]))]
        def desired(i, j):
            fmag = params["force"]["desired"][self.s.segment_force_index[i]][:, None]
            beta = z["beta"][self.s.segment_alpha_index[i]][:, :, None]                 # (k, ν-1, 1)
            return fmag * (nrm[j] + jnp.sum(beta * kin["tangents"][j], axis=1))

        rows += self._motion_and_force_rows(z, h, desired)
        j = self._contact_knot
        r, w, wd = kin["lever"][j], kin["om_w"][j], kin["omd_w"][j]
        rows += [("contact kinematics", c[j] - y[j] - r),
                 ("contact kinematics", cd[j] - yd[j] - body.spin(w, r)),
                 ("contact kinematics", cdd[j] - a[j] - body.spin(wd, r) - body.spin(w, body.spin(w, r)))]
        rows += [("object stops at handover", yd[self._handover])]
        ini = params["initial"]
        rows += [("initial state", q) for q in (y[0] - ini["position"], yd[0] - ini["velocity"],
                                                 c[0] - ini["ee_position"], cd[0],
                                                 th[0] - ini["orientation"], om[0] - ini["angular_velocity"])]
        goal = params["goal"]
        if self.s.goal_velocity:      # along the approach; across it the bounds allow goal.drift
            u = ini["velocity"] / jnp.linalg.norm(ini["velocity"])
            rows += [("goal velocity", jnp.atleast_1d(u @ (yd[-1] - goal["velocity"])))]
        if self.s.goal_position:
            rows += [("goal position", y[-1] - goal["position"])]
        return rows

    # --- inequalities ---------------------------------------------------------------------
    def _ineq_rows(self, x, params):
        z = self.unpack(x)
        kin = self.kinematics(z, params)
        y, c, cd, f = z["y"], z["c"], z["cd"], z["f"]
        rob = params["robot"]
        rows = self._velocity_jump_rows(cd, rob)
        j = self._free_knot
        local = jnp.einsum("kji,kj->ki", kin["R"][j], c[j] - y[j])
        sdf = jax.vmap(lambda p: surfaces.signed_distance(self.body.shape, p, params["object"]))(local)
        rows += [("non-penetration", -sdf)]
        j = self._contact_knot
        nrm = kin["normal"][j]
        fn = jnp.sum(f[j] * nrm, axis=-1)
        rows += [("pushing force", -fn), ("max force", fn - rob["max_force"])]
        if self.nu > 1:
            ft = jnp.einsum("kti,ki->kt", kin["tangents"][j], f[j])
            signs = jnp.asarray(physics.pyramid_signs(self.nu - 1))
            rows += [("friction pyramid", ft @ signs.T - physics.MU_CONTACT * fn[:, None])]
        return rows

    # --- bounds, labels, guess, scale ------------------------------------------------------
    def _knot_table(self, fill):
        return {name: np.full((self.s.n_knots, w), fill, dtype=object if fill is None else float)
                for name, w in zip(self.fields, self.widths)}

    def bounds(self, params):
        s, n = self.s, self.s.n_knots
        rob, ini, goal = params["robot"], params["initial"], params["goal"]
        full = lambda v, w: jnp.broadcast_to(v, (n, w)) + 0.0  # noqa: E731
        inf = {k: full(jnp.inf, w) for k, w in zip(self.fields, self.widths)}
        lo, hi = {k: -v for k, v in inf.items()}, dict(inf)
        lo["c"], hi["c"] = full(rob["workspace_lo"], self.nu), full(rob["workspace_hi"], self.nu)
        lo["cdd"], hi["cdd"] = full(-rob["max_acceleration"], self.nu), full(rob["max_acceleration"], self.nu)
        lo["th"] = full(ini["orientation"] - goal["max_rotation"], self.r)
        hi["th"] = full(ini["orientation"] + goal["max_rotation"], self.r)
        lo["om"], hi["om"] = lo["om"].at[-1].set(-goal["spin"]), hi["om"].at[-1].set(goal["spin"])
        if s.goal_velocity:
            lo["yd"] = lo["yd"].at[-1].set(goal["velocity"] - goal["drift"])
            hi["yd"] = hi["yd"].at[-1].set(goal["velocity"] + goal["drift"])
        t, fa, cp = params["timing"]["dt"], physics.alpha_range(s, params), params["object"]["contact_point"]
        na = len(s.stages)
        pack = lambda d: jnp.concatenate([d[k] for k in self.fields], axis=1).ravel()  # noqa: E731
        mu = jnp.full(self.n_beta, physics.MU_CONTACT)
        lower = jnp.concatenate([pack(lo), jnp.full(s.n_phases, t[0]), jnp.full(na, fa[0]), -mu, cp[:1][: self.n_s]])
        upper = jnp.concatenate([pack(hi), jnp.full(s.n_phases, t[1]), jnp.full(na, fa[1]), mu, cp[1:][: self.n_s]])
        return lower, upper

    def row_labels(self, params):
        x = jnp.zeros(self.n)

        def names(rows_fn):
            found = []
            shapes = jax.eval_shape(lambda x_: [found.append(k) or q for k, q in rows_fn(x_, params)], x)
            return np.concatenate([np.full(int(np.prod(q.shape)), k, dtype=object) for k, q in zip(found, shapes)])

        t = self._knot_table(None)
        t["c"][:], t["cdd"][:], t["th"][:] = "workspace", "acceleration limit", "rotation limit"
        t["om"][-1] = "final spin"
        if self.s.goal_velocity:
            t["yd"][-1] = "goal drift"
        knots = np.concatenate([t[k] for k in self.fields], axis=1).ravel()
        s = self.s
        bounds = np.concatenate([knots, np.full(s.n_phases, "step length", dtype=object),
                                 np.full(len(s.stages), "stiffness α", dtype=object),
                                 np.full(self.n_beta, "tangential share β", dtype=object),
                                 np.full(self.n_s, "contact point", dtype=object)])
        return {"eq": names(self._eq_rows), "ineq": names(self._ineq_rows), "bounds": bounds}

    def initial_guess(self, params):
        """`jaxto.problem.guess` for the translation; θ, ω at their initial values; c blended onto the off-centre point."""
        z = guess.guess(self, params)
        ini, obj = params["initial"], params["object"]
        cp = obj["contact_point"]
        s_val = (cp[0] + cp[1]) / 2
        p_b, _ = surfaces.surface_point(self.body.shape, s_val, obj, self.nu)
        delta = body.rotation(ini["orientation"]) @ p_b - physics.contact_point(jnp.zeros(self.nu), params)
        kc = int(np.argmax(self._in_contact))
        t = jnp.concatenate([jnp.zeros(1), jnp.cumsum(self.step_lengths(z))])
        u = jnp.clip(t / jnp.maximum(t[max(kc - 1, 0)], 1e-3), 0.0, 1.0)[:, None]
        w = jnp.where(jnp.arange(self.s.n_knots)[:, None] >= kc, 1.0, 10 * u**3 - 15 * u**4 + 6 * u**5)
        z["c"] = z["c"] + w * delta
        z["th"] = jnp.zeros((self.s.n_knots, self.r)) + ini["orientation"]
        z["om"] = jnp.zeros((self.s.n_knots, self.r)) + ini["angular_velocity"]
        z["s"] = jnp.atleast_1d(s_val)
        z["beta"] = jnp.zeros((len(self.s.stages), self.nu - 1))
        return self.pack(z)

    def coasting_guess(self, params):
        """The coasting guess (docs/formulation.md), θ and ω at their initial values."""
        s, ini = self.s, params["initial"]
        dt0 = jnp.full(s.n_phases, 0.05)
        t = jnp.concatenate([jnp.zeros(1), jnp.cumsum(dt0[s.segment_phase])])[:, None]
        zeros = jnp.zeros((s.n_knots, self.nu))
        rot = jnp.zeros((s.n_knots, self.r))
        z = {"y": ini["position"] + t * ini["velocity"], "yd": zeros + ini["velocity"],
             "c": zeros + ini["ee_position"], "cd": zeros, "cdd": zeros, "f": zeros, "fd": zeros,
             "th": rot + ini["orientation"], "om": rot + ini["angular_velocity"], "dt": dt0,
             "alpha": jnp.full(len(s.stages), 5.0), "beta": jnp.zeros((len(s.stages), self.nu - 1)),
             "s": jnp.atleast_1d(params["object"]["contact_point"].mean())}
        return self.pack(z)

    def typical_scale(self, params):
        s, nu = self.s, self.nu
        v0 = jnp.linalg.norm(params["initial"]["velocity"])
        fmag = jnp.max(params["force"]["desired"]) if s.force_stages else 1.0
        amax = params["robot"]["max_acceleration"]
        per = jnp.concatenate([jnp.repeat(jnp.stack([1.0, v0, 1.0, v0, amax, fmag, 10.0 * fmag]), nu),
                               jnp.ones(2 * self.r)])
        knots = jnp.broadcast_to(per, (s.n_knots, self.knot_block)).ravel()
        return jnp.concatenate([knots, jnp.full(s.n_phases, 0.05), jnp.full(len(s.stages), 5.0),
                                jnp.full(self.n_beta, 0.1), jnp.full(self.n_s, 0.05)])
