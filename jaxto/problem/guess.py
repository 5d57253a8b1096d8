"""A physically consistent first guess: the plan a simple rule would make, for the SQP to start from.

The coasting guess (docs/formulation.md, "Initial guess") (object coasting, end-effector resting) violates the contact
kinematics at every contact knot, and from it the SQP spent most tasks of the envelope in
poor regions.  This guess instead makes contact at a point chosen so that halting fits the
workspace: halting with the softest cd-DS (the smallest α) whose force, rising from zero at
first contact, stops the object within 75 % of the workspace's extent; pushing back to the
goal position, if there is one, as stiffly as allowed.  Rolling friction (deceleration μ_r g
along the motion while it moves) slows the object in free motion and helps the halt: the
contact rule uses the speed the object arrives with, and contact is made where it still
arrives with a quarter of its initial speed or more.  The object's trajectory integrates the
trapezoidal dynamics exactly (the smoothed friction law implicitly, by Newton per segment), the
end-effector rides on it in contact and follows a quintic from rest to the contact state in free
motion.  Pure JAX of the parameters; the Python loops run over phases only (static); the
iterations are `fori_loop`s, to keep the compiled module small.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxto.problem import physics
from jaxto.problem.phases import CONTACT

DT_FREE = 0.05     # ΔT of phases the rule has no duration for
ARRIVAL = 0.25     # the least share of its initial speed the object may reach contact with
CAP = 0.9          # the share of M a_max the guess's contact force keeps within


def _rising(f_d, alpha, t):
    """The cd-DS force rising from zero towards f_d, t after contact: f_d (1 − (1 + αt) e^(−αt))."""
    return f_d * (1.0 - (1.0 + alpha * t) * jnp.exp(-alpha * t))


def _halt_time(v, f_d, mass, alpha, decel=0.0):
    """Time for the cd-DS force rising from zero towards f_d, with the friction's deceleration
    decel, to stop mass·v (Newton on the closed form)."""
    def newton(_, t):
        e = jnp.exp(-alpha * t)
        impulse = f_d * (t - 2.0 / alpha + (2.0 + alpha * t) * e / alpha)
        force = _rising(f_d, alpha, t) + mass * decel
        return t - (impulse - mass * (v - decel * t)) / jnp.maximum(force, 1e-9)   # the momentum friction leaves

    return jax.lax.fori_loop(0, 6, newton, mass * v / (f_d + mass * decel) + 2.0 / alpha)


def _halt_distance(t, v, f_d, mass, alpha, decel=0.0):
    e = jnp.exp(-alpha * t)
    y = t**2 / 2 - 2 * t / alpha + 3 / alpha**2 - (3 + alpha * t) * e / alpha**2
    return (v - decel * t / 2) * t - f_d / mass * y


def _decel(params):
    """The rolling friction's deceleration μ_r g while the object moves."""
    return params["object"]["rolling_friction"] * physics.GRAVITY


def _quintic(p0, p1, v1, duration, tau, v0=0.0):
    """Position, velocity, acceleration at times tau of the quintic from (p0, v0, a = 0) to (p1, v1, a = 0)."""
    def pos(t):
        s = t / duration
        h1 = 10 * s**3 - 15 * s**4 + 6 * s**5
        hv = duration * (-4 * s**3 + 7 * s**4 - 3 * s**5)
        h0 = duration * (s - 6 * s**3 + 8 * s**4 - 3 * s**5)
        return p0 + h1 * (p1 - p0) + hv * v1 + h0 * v0

    vel = jax.jacfwd(pos)
    return jax.vmap(pos)(tau), jax.vmap(vel)(tau), jax.vmap(jax.jacfwd(vel))(tau)


def approach(s, params):
    """The contact rule: α per force stage, and for the halt the free-motion time T_0 until contact,
    the speed v_c the object arrives with, the halting time and distance from there.

    α: halting as softly as lets it take 75 % of the workspace's extent along the motion
    (bisection on log α), pushing as stiffly as allowed (what the cost rewards).  Contact is
    placed so that the halt ends 10 % short of the workspace's far end, but no further than the
    object reaches with ARRIVAL of its speed under friction; α, contact and v_c are iterated to agree."""
    ini, rob = params["initial"], params["robot"]
    v0 = ini["velocity"]
    speed = jnp.linalg.norm(v0)
    m = v0 / speed                                         # direction of motion (−n)
    mass, b = params["object"]["mass"], params["object"]["half_size"]
    decel = _decel(params)
    lo_t, hi_t = params["timing"]["dt"][0], params["timing"]["dt"][1]
    hi_m = jnp.sum(jnp.maximum(rob["workspace_hi"] * m, rob["workspace_lo"] * m))
    lo_m = jnp.sum(jnp.minimum(rob["workspace_hi"] * m, rob["workspace_lo"] * m))
    extent = jnp.sum(jnp.abs(rob["workspace_hi"] - rob["workspace_lo"]) * jnp.abs(m))
    a_lo, a_hi = (jnp.log(a) for a in physics.alpha_range(s, params))
    n_free = sum(p.knots for p in s.phases[: _first_contact_phase(s)])
    face0 = ini["position"] @ m + b
    furthest = (1 - ARRIVAL**2) / 2 * speed**2 / jnp.maximum(decel, 1e-12)   # where it keeps ARRIVAL of its speed

    def free_time(dist):
        """T_0 and v_c for a halt of length dist ending 10 % short of the far end."""
        contact = jnp.clip(hi_m - dist - 0.1 * (hi_m - lo_m), lo_m, hi_m)
        d = jnp.minimum(contact - face0, furthest)
        t0 = d / speed * (2 / (1 + jnp.sqrt(1 - 2 * decel * d / speed**2)))   # d = speed t0 − decel t0²/2
        t0 = jnp.clip(t0, n_free * lo_t, n_free * hi_t) if n_free else 0.0 * t0
        return t0, jnp.maximum(speed - decel * t0, ARRIVAL * speed)

    out = {"alpha": {1: jnp.exp(a_hi)}, "halt": None, "reach": 0.0}
    if -1 not in s.force_stages:
        out["free_time"] = free_time(0.0)[0]
        return out
    f_d = params["force"]["desired"][s.force_stages.index(-1)]
    cap = force_cap(params)

    def reach(v, a):
        return _halt_distance(_halt_time(v, f_d, mass, a, decel), v, f_d, mass, a, decel)

    def agree(_, c):
        v = c[0]

        def bisect(_, lh):                                 # the halting distance falls with α
            lo, hi = lh
            mid = (lo + hi) / 2
            far = reach(v, jnp.exp(mid)) > 0.75 * extent
            return jnp.where(far, mid, lo), jnp.where(far, hi, mid)

        def soft(_, lh):                                   # the force at the halt's end rises with α
            lo, hi = lh
            mid = (lo + hi) / 2
            a = jnp.exp(mid)
            t = _halt_time(v, f_d, mass, a, decel)
            over = _rising(f_d, a, t) > cap
            return jnp.where(over, lo, mid), jnp.where(over, mid, hi)

        alpha = jnp.exp(jnp.minimum(jax.lax.fori_loop(0, 24, bisect, (a_lo, a_hi))[1],
                                    jax.lax.fori_loop(0, 24, soft, (a_lo, a_hi))[0]))
        t0, v_c = free_time(reach(v, alpha))
        return v_c, alpha, t0

    v_c, alpha, t0 = jax.lax.fori_loop(0, 3, agree, (speed, jnp.exp(a_lo), 0.0 * speed))
    halt = _halt_time(v_c, f_d, mass, alpha, decel)
    out.update(alpha={**out["alpha"], -1: alpha}, free_time=t0, halt=halt,
               reach=_halt_distance(halt, v_c, f_d, mass, alpha, decel))
    return out


def force_cap(params):
    """CAP of the force M a_max with which the end-effector, riding on the object, still keeps
    within its acceleration limit."""
    return CAP * params["object"]["mass"] * params["robot"]["max_acceleration"]


def push_alpha(s, params, rule, dt):
    """α of the pushing stage: as stiff as allowed, but no stiffer than lets the force, relaxing from
    the halt's end towards f_d, stay within `force_cap` over the push ((1 + x) e⁻ˣ = the share of
    the force step left, x = α T_push, by bisection)."""
    a_hi = physics.alpha_range(s, params)[1]
    f_d = params["force"]["desired"][s.force_stages.index(1)]
    cap = force_cap(params)
    push = sum(dt[i] * p.knots for i, p in enumerate(s.phases) if p.mode == CONTACT and p.stage == 1)
    f_h = jnp.minimum(_halt_end_force(params, s, rule), cap)
    share = jnp.clip((f_d - cap) / jnp.maximum(f_d - f_h, 1e-9), 1e-12, 1.0)

    def bisect(_, lh):
        lo, hi = lh
        mid = (lo + hi) / 2
        left = (1 + mid) * jnp.exp(-mid) < share            # too stiff: less than share of the step left
        return jnp.where(left, lo, mid), jnp.where(left, mid, hi)

    x = jax.lax.fori_loop(0, 40, bisect, (0.0, 50.0))[0]
    return jnp.where(f_d > cap, jnp.minimum(a_hi, x / push), a_hi)


def _halt_end_force(params, s, rule):
    if rule["halt"] is None:
        return 0.0
    f_d, a, t = params["force"]["desired"][s.force_stages.index(-1)], rule["alpha"][-1], rule["halt"]
    return _rising(f_d, a, t)


def durations(s, params, rule):
    """ΔT per phase (rule: `approach`): free motion until the chosen contact, halting until the
    object stops, pushing to y*."""
    ini = params["initial"]
    speed = jnp.linalg.norm(ini["velocity"])
    m = ini["velocity"] / speed
    mass, b = params["object"]["mass"], params["object"]["half_size"]
    decel = _decel(params)
    lo_t, hi_t = params["timing"]["dt"][0], params["timing"]["dt"][1]
    f_d = {st: params["force"]["desired"][i] for i, st in enumerate(s.force_stages)}
    total = {}
    if rule["halt"] is not None:
        total[-1] = rule["halt"]
    if any(p.knots for p in s.phases[: _first_contact_phase(s)]):
        total[0] = rule["free_time"]
    if 1 in f_d and s.goal_position:
        t0, face0 = total.get(0, 0.0), ini["position"] @ m + b
        stop = face0 - b + (speed - decel * t0 / 2) * t0 + rule["reach"]
        dist = jnp.maximum(stop - params["goal"]["position"] @ m, 0.01)
        push = jnp.minimum(f_d[1], force_cap(params) / 2)             # the force rising towards the cap at most
        push = jnp.maximum(push - mass * decel, 0.1 * push)          # net of friction while pushing back
        total[1] = jnp.sqrt(2 * mass * dist / push)
    knots = {}
    for i, p in enumerate(s.phases):
        key = p.stage if p.mode == CONTACT else (0 if i < _first_contact_phase(s) else None)
        knots[key] = knots.get(key, 0) + p.knots
    out = []
    for i, p in enumerate(s.phases):
        key = p.stage if p.mode == CONTACT else (0 if i < _first_contact_phase(s) else None)
        dt = total[key] / knots[key] if key in total else DT_FREE
        out.append(jnp.clip(dt, lo_t, hi_t))
    return jnp.stack(out)


def _friction_loss(u, h, decel):
    """L_i, the speed along the motion that friction has taken by knot i from the frictionless
    speeds u: the implicit trapezoid L_{i+1} = L_i + h_i/2 μ_r g (φ(u_i − L_i) + φ(u_{i+1} − L_{i+1})),
    φ(w) = w / sqrt(w² + ε²), solved by Newton per segment (its residual's slope is ≥ 1)."""
    eps2 = physics.FRICTION_EPS**2
    phi = lambda w: w / jnp.sqrt(w**2 + eps2)                 # noqa: E731

    def segment(loss, seg):
        u0, u1, hi = seg
        k = hi / 2 * decel
        base = loss + k * phi(u0 - loss)

        def newton(_, x):
            w = u1 - x
            return x - (x - base - k * phi(w)) / (1 + k * eps2 / (w**2 + eps2) ** 1.5)

        nxt = jax.lax.fori_loop(0, 8, newton, base + k * phi(u1 - loss))
        return nxt, nxt

    _, rest = jax.lax.scan(segment, jnp.zeros_like(u[0]), (u[:-1], u[1:], h))
    return jnp.concatenate([jnp.zeros(1), rest])


def _first_contact_phase(s):
    return next(i for i, p in enumerate(s.phases) if p.mode == CONTACT)


def guess(tr, params):
    """The decision-vector dict (as Transcription.unpack gives) of the rule's plan."""
    s = tr.s
    ini = params["initial"]
    n = physics.contact_normal(params)
    mass = params["object"]["mass"]
    rule = approach(s, params)
    dt = durations(s, params, rule)
    if 1 in s.force_stages:
        rule["alpha"][1] = push_alpha(s, params, rule, dt)
    h = dt[s.segment_phase]
    t = jnp.concatenate([jnp.zeros(1), jnp.cumsum(h)])
    # normal force: zero in free motion; the cd-DS closed form within each contact phase
    fn, fdot = jnp.zeros(s.n_knots), jnp.zeros(s.n_knots)
    e, edot, k, prev_fd = 0.0, 0.0, 0, 0.0
    stage_force = {st: params["force"]["desired"][i] for i, st in enumerate(s.force_stages)}
    alphas = rule["alpha"]
    for p in s.phases:
        idx = np.arange(k, k + p.knots + (1 if k + p.knots == s.n_segments else 0))
        if p.mode == CONTACT:
            f_d = stage_force[p.stage]
            if k == 0 or s.knot_mode[k - 1] != CONTACT:
                e, edot = -f_d, 0.0                        # the first contact knot carries no force
            else:
                e, edot = e + prev_fd - f_d, edot
            a = alphas[p.stage]
            tau = t[idx] - t[k]
            decay = jnp.exp(-a * tau)
            fn = fn.at[idx].set(f_d + (e + (edot + a * e) * tau) * decay)
            fdot = fdot.at[idx].set((edot - a * (edot + a * e) * tau) * decay)
            end = t[k + p.knots] - t[k]
            e, edot = ((e + (edot + a * e) * end) * jnp.exp(-a * end),
                       (edot - a * (edot + a * e) * end) * jnp.exp(-a * end))
            prev_fd = f_d
        k += p.knots
    in_contact = jnp.asarray(s.knot_mode == CONTACT, float)
    f = (fn * in_contact)[:, None] * n
    fd = (fdot * in_contact)[:, None] * n if tr.aware else jnp.zeros_like(f)
    # the object: trapezoidal integration of a = f / M, less what friction takes along the motion
    # (exact for the discrete dynamics)
    a = f / mass
    yd = ini["velocity"] + jnp.concatenate([jnp.zeros((1, tr.nu)), jnp.cumsum(h[:, None] / 2 * (a[:-1] + a[1:]), 0)])
    m = -n
    loss = _friction_loss(yd @ m, h, _decel(params))[:, None]
    yd = yd - loss * m
    a = a - _decel(params) * (yd @ m)[:, None] / jnp.sqrt((yd @ m)[:, None] ** 2 + physics.FRICTION_EPS**2) * m
    y = ini["position"] + jnp.concatenate([jnp.zeros((1, tr.nu)), jnp.cumsum(h[:, None] / 2 * (yd[:-1] + yd[1:]), 0)])
    # the end-effector: on the object in contact; before it, a quintic to the state that the
    # transition segment (c_{k} = c_{k-1} + h ċ_{k-1}, no velocity jump) requires at knot k-1
    c, cd, cdd = physics.contact_point(y, params), yd, a
    kc = int(np.argmax(s.knot_mode == CONTACT))
    if kc > 0:
        hk = h[kc - 1]
        target = c[kc] - hk * yd[kc]
        free = np.arange(kc)
        pc, vc, ac = _quintic(ini["ee_position"], target, yd[kc], jnp.maximum(t[kc - 1], 1e-3), t[free],
                              ini["ee_velocity"])
        lo, hi = params["robot"]["workspace_lo"], params["robot"]["workspace_hi"]
        c, cd, cdd = c.at[free].set(jnp.clip(pc, lo, hi)), cd.at[free].set(vc), cdd.at[free].set(ac)
    after = np.flatnonzero((s.knot_mode != CONTACT) & (np.arange(s.n_knots) > kc))
    if after.size:                                       # free motion after contact: hold still
        last = c[after[0] - 1]
        c, cd, cdd = c.at[after].set(last), cd.at[after].set(0.0), cdd.at[after].set(0.0)
    return {"y": y, "yd": yd, "c": c, "cd": cd, "cdd": cdd, "f": f, "fd": fd, "dt": dt,
            "alpha": jnp.stack([alphas[st] for st in s.stages]) if s.stages else jnp.zeros(0)}


def desired_start(s, params):
    """f_d [N] per force stage (s.force_stages) that the guess of a free desired force (force.desired_range)
    starts from: the task's, but a free halting stage's 3× the constant force that stops the object
    within 75 % of the workspace's extent along the motion (a cd-DS rising from zero towards it then
    halts there at a moderate α); each within its stage's range."""
    f = params["force"]["desired"]
    rng = params["force"]["desired_range"]                       # (len(s.free_desired), 2)
    v0, rob = params["initial"]["velocity"], params["robot"]
    speed = jnp.linalg.norm(v0)
    extent = jnp.sum(jnp.abs(rob["workspace_hi"] - rob["workspace_lo"]) * jnp.abs(v0 / speed))
    need = params["object"]["mass"] * speed**2 / (2 * 0.75 * extent)
    for k, st in enumerate(s.free_desired):
        i = s.force_stages.index(st)
        start = 3 * need if st == -1 else f[i]
        f = f.at[i].set(jnp.clip(start, rng[k, 0], rng[k, 1]))
    return f
