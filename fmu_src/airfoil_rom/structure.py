"""Typical section in plunge and pitch with a combined freeplay + cubic pitch spring (Eqs. 1-9).

Dimensionless equations of motion (Eq. 6 with its errata corrected), with
h_bar = h/b positive down, alpha positive nose up, tau = omega_alpha t::

    [1/r^2   x/r^2] [h_bar'']          [h_bar']   [w^2/r^2  0] [h_bar]   [-L b / k_alpha   ]   [0         ]
    [x/r^2   1    ] [alpha'' ] + C_bar [alpha'] + [0        0] [alpha] = [ M_ea / k_alpha  ] - [f(alpha)  ]

with r = r_alpha, x = x_alpha, w = omega_h/omega_alpha, f(alpha) = f_n(alpha)/k_alpha the
restoring pitch moment of Eq. (1), and C_bar the structural damping of :func:`damping_matrix`
(zero in the paper, an addition here).

Departures from the printed paper
---------------------------------
* Mass matrix: Lagrange's equations (3)-(4) give m h'' + m x_a a'' + k_h h = -L and
  m x_a h'' + m r_a^2 a'' + f_n = M_ea. Dividing the plunge row by k_alpha/b and
  the pitch row by k_alpha = m r_a^2 omega_a^2 gives the symmetric matrix above;
  the printed lower-left entry x_alpha (Eqs. 6, 9) should be x_alpha / r_alpha^2.
* Plunge stiffness: (omega_h/omega_alpha)^2 / r_alpha^2 as in Eq. (9); Eq. (6)
  prints it without the 1/r_alpha^2.
* Eq. (5)/(7) are run together by the OCR; here f_a alpha + f_b + f_c = f(alpha).
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import PitchStiffness, SectionParams

__all__ = [
    "mass_matrix",
    "damping_matrix",
    "linear_stiffness_matrix",
    "pitch_moment",
    "pitch_moment_slope",
    "freeplay_moment",
    "cubic_moment",
    "pitch_region",
    "shortest_period",
]


def mass_matrix(sec: SectionParams) -> np.ndarray:
    """Dimensionless mass matrix M_bar (Eq. 9, lower-left entry corrected to x/r^2)."""
    r2 = sec.r_alpha**2
    return np.array([[1.0 / r2, sec.x_alpha / r2], [sec.x_alpha / r2, 1.0]])


def damping_matrix(sec: SectionParams) -> np.ndarray:
    """Dimensionless viscous structural damping C_bar, multiplying [h_bar', alpha'] in Eq. (6).

    Dimensional m h_dd + c_h h_d + ... with c_h = 2 zeta_h m omega_h, and I_a a_dd + c_a a_d + ...
    with c_a = 2 zeta_alpha I_alpha omega_alpha (Lee, Price & Wong 1999). With h = b h_bar,
    t = tau/omega_alpha and the rows divided by k_alpha/b and k_alpha = m r_alpha^2 b^2 omega_alpha^2
    (as for the mass matrix): C_bar = diag(2 zeta_h omega_ratio / r_alpha^2, 2 zeta_alpha).
    """
    return np.diag([2.0 * sec.zeta_h * sec.omega_ratio / sec.r_alpha**2, 2.0 * sec.zeta_alpha])


def linear_stiffness_matrix(sec: SectionParams, pitch: float = 1.0) -> np.ndarray:
    """K_bar of Eq. (9) with pitch entry ``pitch`` (1 for the linear spring, 0 in freeplay)."""
    return np.array([[sec.omega_ratio**2 / sec.r_alpha**2, 0.0], [0.0, pitch]])


def shortest_period(section: SectionParams) -> float:
    """Shortest in-vacuo structural period in tau: 2 pi / the highest coupled natural frequency (Eq. 9)."""
    w2 = np.linalg.eigvals(np.linalg.solve(mass_matrix(section), linear_stiffness_matrix(section))).real
    return 2.0 * math.pi / math.sqrt(max(float(w2.max()), 1e-300))


def freeplay_moment(alpha, alpha_s: float):
    """f_l(alpha)/k_alpha of Eq. (2): the linear spring with a dead band of half-width alpha_s."""
    alpha = np.asarray(alpha, dtype=float)
    return np.where(alpha > alpha_s, alpha - alpha_s, np.where(alpha < -alpha_s, alpha + alpha_s, 0.0))


def cubic_moment(alpha, stiff: PitchStiffness):
    """f_c of Eq. (7): eta_k (alpha -/+ alpha_s)^3 outside the freeplay band, 0 inside."""
    d = freeplay_moment(alpha, stiff.alpha_s)
    return stiff.eta_k * d**3


def pitch_moment(alpha, stiff: PitchStiffness):
    """Restoring pitch moment f_n(alpha)/k_alpha of Eq. (1), alpha in radians.

    (alpha - alpha_s) + eta_k (alpha - alpha_s)^3 above alpha_s, 0 in the band,
    and the odd mirror below -alpha_s. Continuous, with a slope jump at +-alpha_s.
    """
    d = freeplay_moment(alpha, stiff.alpha_s)
    return d + stiff.eta_k * d**3


def pitch_moment_slope(alpha, stiff: PitchStiffness):
    """d f / d alpha: 0 inside the band, 1 + 3 eta_k (|alpha| - alpha_s)^2 outside."""
    d = freeplay_moment(alpha, stiff.alpha_s)
    inside = np.abs(np.asarray(alpha, dtype=float)) <= stiff.alpha_s
    return np.where(inside, 0.0, 1.0 + 3.0 * stiff.eta_k * d**2)


def pitch_region(alpha: float, alpha_s: float) -> int:
    """-1 below -alpha_s, 0 in the freeplay band (inclusive), +1 above alpha_s."""
    if alpha > alpha_s:
        return 1
    if alpha < -alpha_s:
        return -1
    return 0
