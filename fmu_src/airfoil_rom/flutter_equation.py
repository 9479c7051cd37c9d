"""The flutter equation of the typical section with Theodorsen's aerodynamics (Eq. 6).

M_bar u'' + C_bar u' + K_bar u = Q u with u = [h_bar, alpha]: the dimensionless structural
equation of Zhao & Hu (2004, Eq. 6) with Theodorsen's generalised forces Q on the right. The
classical flutter solvers (:mod:`airfoil_rom.vg_method`, :mod:`airfoil_rom.pk_method`) take
their matrices from here and raise :class:`NoFlutterCrossing` when the equation has no
neutral point in the range searched.

Conventions are those of :mod:`airfoil_rom.theodorsen` (lengths in semichords b, h_bar = h/b
positive down, alpha nose up, tau = omega_alpha t, U = U_inf/(omega_alpha b),
k = (omega/omega_alpha)/U). The structural matrices come from one place,
:func:`structural_matrices`, for both methods.

Viscous structural damping. With ``SectionParams.zeta_h``/``zeta_alpha`` the structure is
M_bar u'' + C_bar u' + K_bar u = Q u, C_bar = diag(2 zeta_h omega_ratio / r_alpha^2,
2 zeta_alpha) (Lee, Price & Wong 1999; Eq. 6 with the rows scaled like the mass matrix).
How each solver treats it is said in its module.

References
----------
T. Theodorsen, "General theory of aerodynamic instability and the mechanism of
flutter", NACA Report 496 (1935).
B. H. K. Lee, S. J. Price, Y. S. Wong, "Nonlinear aeroelastic analysis of airfoils: bifurcation
and chaos", Progress in Aerospace Sciences 35 (1999) 205-334 (the viscous damping ratios).
Y. H. Zhao, H. Y. Hu, J. Sound Vib. 276 (2004) 491-510, Eq. (6) and Section 6.1.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import SectionParams, check_range
from .structure import damping_matrix, linear_stiffness_matrix, mass_matrix
from .theodorsen import _section

__all__ = ["NoFlutterCrossing", "structural_matrices", "aero_matrix", "aero_matrix_parts", "c_label"]


class NoFlutterCrossing(RuntimeError):
    """A classical flutter solver found no flutter crossing in the range it searched.

    The message names the method, the range searched and why nothing was found
    (for instance: every branch stays damped, with the least damped value).
    """


def structural_matrices(section: SectionParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Dimensionless mass, damping and stiffness matrices (M_bar, C_bar, K_bar) of Eq. (6)/(9).

    M_bar u'' + C_bar u' + K_bar u = Q u with u = [h_bar, alpha], the linear
    pitch spring, and the viscous structural damping
    C_bar = diag(2 zeta_h omega_ratio / r_alpha^2, 2 zeta_alpha)
    (:func:`airfoil_rom.structure.damping_matrix`; zero for the paper's
    section). The one place from which the V-g and p-k solvers take the
    structure.
    """
    sec = _section(section)
    return mass_matrix(sec), damping_matrix(sec), linear_stiffness_matrix(sec)


def aero_matrix_parts(section: SectionParams, C: complex) -> tuple[np.ndarray, ...]:
    """Q2, Q1(C), Q0(C) with Q(s, U) = s^2 Q2 + U s Q1 + U^2 Q0 (see :func:`aero_matrix`).

    Parameters
    ----------
    section : SectionParams
    C : complex
        Value of the lift-deficiency function.

    Returns
    -------
    (Q2, Q1, Q0) : tuple of 2x2 complex ndarrays
    """
    sec = _section(section)
    a = sec.a
    c = complex(C)
    f = 1.0 / (sec.mu * sec.r_alpha**2)  # (1/(pi mu r^2)) * pi
    e = 0.5 - a
    Q2 = f * np.array([[-1.0, a], [a, -(0.125 + a * a)]], dtype=complex)
    Q1 = f * np.array(
        [[-2.0 * c, -(1.0 + 2.0 * c * e)], [2.0 * (a + 0.5) * c, -e + 2.0 * (a + 0.5) * c * e]],
        dtype=complex,
    )
    Q0 = f * np.array([[0.0, -2.0 * c], [0.0, 2.0 * (a + 0.5) * c]], dtype=complex)
    return Q2, Q1, Q0


def aero_matrix(s: complex, U: float, section: SectionParams, C: complex) -> np.ndarray:
    """Theodorsen's generalised aerodynamic forces for motion e^{s tau}.

    Returns Q such that (1/(pi mu r_alpha^2)) [-l; m] = Q [h_bar; alpha], the
    right-hand side of the dimensionless structural equation (Eq. 6), with l, m
    Theodorsen's lift and moment (see :mod:`airfoil_rom.theodorsen`).
    Q = s^2 Q2 + U s Q1(C) + U^2 Q0(C) with, for f = 1/(mu r_alpha^2) and
    e = 1/2 - a,

        Q2 = f [[-1, a], [a, -(1/8 + a^2)]]
        Q1 = f [[-2C, -(1 + 2 e C)], [2 (a + 1/2) C, -e + 2 (a + 1/2) e C]]
        Q0 = f [[0, -2C], [0, 2 (a + 1/2) C]].

    Strictly, Theodorsen's theory holds for s = i k U (harmonic motion); for
    other s this is the usual p-k continuation with C evaluated elsewhere.

    Parameters
    ----------
    s : complex
        Laplace variable in tau time.
    U : float
        Reduced velocity U_inf / (omega_alpha b), U > 0.
    section : SectionParams
    C : complex
        Value of the lift-deficiency function used.

    Returns
    -------
    ndarray, shape (2, 2), complex
    """
    U = check_range("U", U, 0.0, None, lo_open=True)
    s = complex(s)
    if not (math.isfinite(s.real) and math.isfinite(s.imag)):
        raise ValueError(f"s must be finite, got {s!r}")
    Q2, Q1, Q0 = aero_matrix_parts(section, C)
    return s * s * Q2 + U * s * Q1 + U * U * Q0


def c_label(C) -> str:
    """How the lift-deficiency function ``C`` is named in a solver's messages."""
    return C if isinstance(C, str) else ("exact" if C is None else "user-supplied")
