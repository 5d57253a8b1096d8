"""Hock-Schittkowski problems HS1-HS21 in the contract's form; the form, the `m` namespace
and the sources of `f_star` are described in `hs_base`."""

from __future__ import annotations

import math

import jax.numpy as jnp
from hs_base import INF, Problem, _p, _rosenbrock  # noqa: E402,F401

# --------------------------------------------------------------------------- HS1
HS1 = _p("hs1", _rosenbrock, (-2.0, 1.0),
         lower=(-INF, -1.5),
         f_star=0.0, x_star=(1.0, 1.0))

# --------------------------------------------------------------------------- HS2
# On the active bound x2 = 1.5 the stationary points solve 400 x1^3 - 598 x1 - 2 = 0,
# x1 = 2a cos((acos(1/(400 a^3)) - 2 pi k)/3), a = sqrt(598/1200).  HS 1981 gives the
# global minimum (k = 0): x1 = 1.224370749, f = 0.0504261879.  From the standard start
# (-2, 1) local methods (SLSQP, IPOPT, any SQP) go to the local minimum k = 2,
# x1 = -1.2237..., f = 4.9412293..., which is what CUTEst's HS2.SIF records as SOLTN
# (4.9412292D+00); that is the value used here.
_hs2_a = math.sqrt(598.0 / 1200.0)
_hs2_th = math.acos(1.0 / (400.0 * _hs2_a ** 3))
_hs2_x1 = 2.0 * _hs2_a * math.cos((_hs2_th - 4.0 * math.pi) / 3.0)
HS2_GLOBAL_F_STAR = 0.0504261879  # at x1 = 2a cos(th/3) = 1.224370749, x2 = 1.5
HS2 = _p("hs2", _rosenbrock, (-2.0, 1.0),
         lower=(-INF, 1.5),
         f_star=100.0 * (1.5 - _hs2_x1 ** 2) ** 2 + (1.0 - _hs2_x1) ** 2,
         x_star=(_hs2_x1, 1.5))

# --------------------------------------------------------------------------- HS3
def _hs3_f(x, params=None, m=jnp):
    return x[1] + 1e-5 * (x[1] - x[0]) ** 2


HS3 = _p("hs3", _hs3_f, (10.0, 1.0), lower=(-INF, 0.0),
         f_star=0.0, x_star=(0.0, 0.0))


# --------------------------------------------------------------------------- HS4
def _hs4_f(x, params=None, m=jnp):
    return (x[0] + 1.0) ** 3 / 3.0 + x[1]


HS4 = _p("hs4", _hs4_f, (1.125, 0.125), lower=(1.0, 0.0),
         f_star=8.0 / 3.0, x_star=(1.0, 0.0))


# --------------------------------------------------------------------------- HS5
def _hs5_f(x, params=None, m=jnp):
    return (m.sin(x[0] + x[1]) + (x[0] - x[1]) ** 2
            - 1.5 * x[0] + 2.5 * x[1] + 1.0)


HS5 = _p("hs5", _hs5_f, (0.0, 0.0), lower=(-1.5, -3.0), upper=(4.0, 3.0),
         f_star=-math.sqrt(3.0) / 2.0 - math.pi / 3.0,
         x_star=(0.5 - math.pi / 3.0, -0.5 - math.pi / 3.0))


# --------------------------------------------------------------------------- HS6
def _hs6_f(x, params=None, m=jnp):
    return (1.0 - x[0]) ** 2


def _hs6_eq(x, params=None, m=jnp):
    return m.stack([10.0 * (x[1] - x[0] ** 2)])


HS6 = _p("hs6", _hs6_f, (-1.2, 1.0), eq=_hs6_eq, f_star=0.0, x_star=(1.0, 1.0))


# --------------------------------------------------------------------------- HS7
def _hs7_f(x, params=None, m=jnp):
    return m.log(1.0 + x[0] ** 2) - x[1]


def _hs7_eq(x, params=None, m=jnp):
    return m.stack([(1.0 + x[0] ** 2) ** 2 + x[1] ** 2 - 4.0])


HS7 = _p("hs7", _hs7_f, (2.0, 2.0), eq=_hs7_eq,
         f_star=-math.sqrt(3.0), x_star=(0.0, math.sqrt(3.0)))


# --------------------------------------------------------------------------- HS8
def _hs8_f(x, params=None, m=jnp):
    return 0.0 * x[0] - 1.0  # constant objective: a pure feasibility problem


def _hs8_eq(x, params=None, m=jnp):
    return m.stack([x[0] ** 2 + x[1] ** 2 - 25.0, x[0] * x[1] - 9.0])


# four solutions (+-a, +-9/a) and (+-9/a, +-a); HS's x* (reached by SLSQP and IPOPT):
_hs8_x1 = math.sqrt((25.0 + math.sqrt(301.0)) / 2.0)
HS8 = _p("hs8", _hs8_f, (2.0, 1.0), eq=_hs8_eq,
         f_star=-1.0, x_star=(_hs8_x1, 9.0 / _hs8_x1))


# --------------------------------------------------------------------------- HS9
def _hs9_f(x, params=None, m=jnp):
    return m.sin(math.pi * x[0] / 12.0) * m.cos(math.pi * x[1] / 16.0)


def _hs9_eq(x, params=None, m=jnp):
    return m.stack([4.0 * x[0] - 3.0 * x[1]])


# minimizers (12k - 3, 16k - 4), k integer, all with f = -0.5 (HS lists k = 0); which
# one a method reaches from x0 = 0 varies (IPOPT: k = -39), so x* is left None.
HS9 = _p("hs9", _hs9_f, (0.0, 0.0), eq=_hs9_eq, f_star=-0.5)


# --------------------------------------------------------------------------- HS10
def _hs10_f(x, params=None, m=jnp):
    return x[0] - x[1]


def _hs10_ineq(x, params=None, m=jnp):
    # HS: -3 x1^2 + 2 x1 x2 - x2^2 + 1 >= 0
    return m.stack([3.0 * x[0] ** 2 - 2.0 * x[0] * x[1] + x[1] ** 2 - 1.0])


HS10 = _p("hs10", _hs10_f, (-10.0, 10.0), ineq=_hs10_ineq,
          f_star=-1.0, x_star=(0.0, 1.0))


# --------------------------------------------------------------------------- HS11
def _hs11_f(x, params=None, m=jnp):
    return (x[0] - 5.0) ** 2 + x[1] ** 2 - 25.0


def _hs11_ineq(x, params=None, m=jnp):
    # HS: -x1^2 + x2 >= 0
    return m.stack([x[0] ** 2 - x[1]])


# x1* = (a - 1/a)/sqrt(6), a = 7.5 sqrt(6) + sqrt(338.5); x2* = x1*^2
_hs11_aa = 7.5 * math.sqrt(6.0) + math.sqrt(338.5)
_hs11_a = math.copysign(abs(_hs11_aa) ** (1.0 / 3.0), _hs11_aa)
_hs11_x1 = (_hs11_a - 1.0 / _hs11_a) / math.sqrt(6.0)
HS11 = _p("hs11", _hs11_f, (4.9, 0.1), ineq=_hs11_ineq,
          f_star=(_hs11_x1 - 5.0) ** 2 + _hs11_x1 ** 4 - 25.0,  # -8.498464223
          x_star=(_hs11_x1, _hs11_x1 ** 2))


# --------------------------------------------------------------------------- HS12
def _hs12_f(x, params=None, m=jnp):
    return 0.5 * x[0] ** 2 + x[1] ** 2 - x[0] * x[1] - 7.0 * x[0] - 7.0 * x[1]


def _hs12_ineq(x, params=None, m=jnp):
    # HS: 25 - 4 x1^2 - x2^2 >= 0
    return m.stack([4.0 * x[0] ** 2 + x[1] ** 2 - 25.0])


HS12 = _p("hs12", _hs12_f, (0.0, 0.0), ineq=_hs12_ineq,
          f_star=-30.0, x_star=(2.0, 3.0))


# --------------------------------------------------------------------------- HS14
def _hs14_f(x, params=None, m=jnp):
    return (x[0] - 2.0) ** 2 + (x[1] - 1.0) ** 2


def _hs14_eq(x, params=None, m=jnp):
    return m.stack([x[0] - 2.0 * x[1] + 1.0])


def _hs14_ineq(x, params=None, m=jnp):
    # HS: -x1^2/4 - x2^2 + 1 >= 0
    return m.stack([0.25 * x[0] ** 2 + x[1] ** 2 - 1.0])


_s7 = math.sqrt(7.0)
HS14 = _p("hs14", _hs14_f, (2.0, 2.0), eq=_hs14_eq, ineq=_hs14_ineq,
          f_star=9.0 - 2.875 * _s7,
          x_star=(0.5 * (_s7 - 1.0), 0.25 * (_s7 + 1.0)))


# --------------------------------------------------------------------------- HS15
def _hs15_ineq(x, params=None, m=jnp):
    # HS: x1 x2 - 1 >= 0,  x1 + x2^2 >= 0
    return m.stack([1.0 - x[0] * x[1], -x[0] - x[1] ** 2])


HS15 = _p("hs15", _rosenbrock, (-2.0, 1.0), ineq=_hs15_ineq,
          upper=(0.5, INF),
          f_star=306.5, x_star=(0.5, 2.0))


# --------------------------------------------------------------------------- HS21
def _hs21_f(x, params=None, m=jnp):
    return 0.01 * x[0] ** 2 + x[1] ** 2 - 100.0


def _hs21_ineq(x, params=None, m=jnp):
    # HS: 10 x1 - x2 - 10 >= 0
    return m.stack([10.0 - 10.0 * x[0] + x[1]])


HS21 = _p("hs21", _hs21_f, (-1.0, -1.0), ineq=_hs21_ineq,
          lower=(2.0, -50.0), upper=(50.0, 50.0),
          f_star=-99.96, x_star=(2.0, 0.0))


from hs_problems_more import (  # noqa: E402
    HS26,
    HS27,
    HS28,
    HS35,
    HS39,
    HS40,
    HS42,
    HS43,
    HS48,
    HS51,
    HS65,
    HS71,
    HS76,
    HS100,
)

PROBLEMS: tuple[Problem, ...] = (
    HS1, HS2, HS3, HS4, HS5, HS6, HS7, HS8, HS9, HS10, HS11, HS12, HS14, HS15,
    HS21, HS26, HS27, HS28, HS35, HS39, HS40, HS42, HS43, HS48, HS51, HS65, HS71,
    HS76, HS100,
)


# ======================================================================= infeasible
# x1 + x2 >= 3 and x1^2 + x2^2 <= 1: the line is 3/sqrt(2) ~ 2.12 from the origin.
def _inf_f(x, params=None, m=jnp):
    return (x[0] - 1.0) ** 2 + (x[1] - 1.0) ** 2


def _inf_ineq(x, params=None, m=jnp):
    return m.stack([3.0 - x[0] - x[1], x[0] ** 2 + x[1] ** 2 - 1.0])


INFEASIBLE = _p("infeasible_disk_halfplane", _inf_f, (0.0, 0.0), ineq=_inf_ineq)


# x2 = 1 + x1^2 and x2 = x1^2 - 1 cannot both hold; the least-squares violation is
# stationary on a whole curve (x2 = x1^2), with a nonzero constraint Jacobian there.
def _inf_eq_f(x, params=None, m=jnp):
    return x[0] ** 2 + x[1] ** 2


def _inf_eq_eq(x, params=None, m=jnp):
    return m.stack([x[1] - x[0] ** 2 - 1.0, x[1] - x[0] ** 2 + 1.0])


INFEASIBLE_EQ = _p("infeasible_nonlinear_eq", _inf_eq_f, (0.5, 0.5), eq=_inf_eq_eq)


# Linear constraints that contradict the bounds: x1 + x2 >= 3 with 0 <= x <= 1.
def _inf_lin_f(x, params=None, m=jnp):
    return x[0] + 2.0 * x[1]


def _inf_lin_ineq(x, params=None, m=jnp):
    return m.stack([3.0 - x[0] - x[1]])


INFEASIBLE_LINEAR = _p("infeasible_linear_bounds", _inf_lin_f, (0.5, 0.5),
                       ineq=_inf_lin_ineq, lower=(0.0, 0.0), upper=(1.0, 1.0))

INFEASIBLE_PROBLEMS: tuple[Problem, ...] = (INFEASIBLE, INFEASIBLE_EQ, INFEASIBLE_LINEAR)

__all__ = ["Problem", "PROBLEMS", "INFEASIBLE", "INFEASIBLE_EQ", "INFEASIBLE_LINEAR",
           "INFEASIBLE_PROBLEMS"] + [p.name.upper() for p in PROBLEMS]
