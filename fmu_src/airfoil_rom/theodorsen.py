"""Theodorsen's frequency-domain aerodynamics and the classical flutter solvers.

This module is the analytical reference against which the vortex-lattice
reduced-order model is checked: the linear flutter boundary of the typical
section of Zhao & Hu (2004) computed from the exact thin-aerofoil theory of
Theodorsen (1935) instead of the discrete vortex lattice.

Contents

* :func:`theodorsen_function` - the exact lift-deficiency function
  C(k) = H1^(2)(k) / (H1^(2)(k) + i H0^(2)(k)) (Theodorsen 1935);
  :func:`jones_function` and :func:`wagner_function` - R. T. Jones' two-term
  approximation and the Wagner step response (exact or Jones);
* :func:`lift_coefficient_plunge`, :func:`lift_coefficient_pitch` - the lift
  coefficients per unit amplitude of Zhao & Hu (2004), Appendix B, Eqs.
  (B.1)-(B.4);
* :func:`aero_matrix` - Theodorsen's generalised forces in the dimensionless
  form of the structural equation (Eq. 6 of the paper);
* :func:`vg_flutter` / :func:`vg_curves` (V-g method) and :func:`pk_flutter`
  / :func:`pk_curves` (p-k method), and :func:`flutter_summary`.

Conventions (as in :mod:`airfoil_rom.structure`): lengths in semichords b,
h_bar = h/b positive down, alpha positive nose up, a the elastic axis behind
mid-chord in semichords, tau = omega_alpha t, U = U_inf/(omega_alpha b),
k = omega b/U_inf; for harmonic motion e^{s tau}, s = i omega/omega_alpha and
k = (omega/omega_alpha)/U. The structural equation is

    M_bar u'' + K_bar u = (1/(pi mu r_alpha^2)) [-l; m],   u = [h_bar, alpha],

with the lift L = rho omega_alpha^2 b^3 l (up) and the moment about the elastic
axis M_ea = rho omega_alpha^2 b^4 m (nose up). Theodorsen's loads, written with
d/dtau = s, are

    l = pi [s^2 h + U s alpha - a s^2 alpha + 2 U C (s h + U alpha + (1/2 - a) s alpha)]
    m = pi [a s^2 h - U (1/2 - a) s alpha - (1/8 + a^2) s^2 alpha
            + 2 U (a + 1/2) C (s h + U alpha + (1/2 - a) s alpha)],

obtained from the dimensional forms (Theodorsen 1935; Bisplinghoff, Ashley &
Halfman 1955, Sec. 5-6) with h = b h_bar, d/dt = omega_alpha d/dtau and
U_inf = U omega_alpha b.

References
----------
T. Theodorsen, "General theory of aerodynamic instability and the mechanism of
flutter", NACA Report 496 (1935).
R. T. Jones, "The unsteady lift of a wing of finite aspect ratio", NACA Report
681 (1940).
B. H. K. Lee, S. J. Price, Y. S. Wong, "Nonlinear aeroelastic analysis of
airfoils: bifurcation and chaos", Prog. Aerospace Sci. 35 (1999) 205-334.
L. Zhao, Z. Hu (Zhao & Hu), J. Sound Vib. 276 (2004) 491-510, Appendix B.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.optimize
from scipy.special import kve

from .parameters import SectionParams, check_range
from .structure import linear_stiffness_matrix, mass_matrix

__all__ = [
    "theodorsen_function",
    "jones_function",
    "wagner_function",
    "lift_coefficient_plunge",
    "lift_coefficient_pitch",
    "aero_matrix",
    "aero_matrix_parts",
    "vg_curves",
    "vg_flutter",
    "pk_eigenvalue",
    "pk_curves",
    "pk_flutter",
    "flutter_summary",
]

# Jones' coefficients of the Wagner function phi(s) = 1 - A1 e^{-b1 s} - A2 e^{-b2 s}.
JONES_A = (0.165, 0.335)
JONES_B = (0.0455, 0.3)

_EULER_GAMMA = 0.57721566490153286061
_K_TINY = 1e-100  # below this C(k) is evaluated from its small-k expansion
_K_LARGE = 1e4  # above this from the asymptotic series of K0, K1 (AMOS fails beyond ~1e9)

TheodorsenSpec = str | Callable | complex | None


# --------------------------------------------------------------------------- validation


def _check_array(name: str, value, lo=None, hi=None, lo_open=False, hi_open=False) -> np.ndarray:
    """Float array of ``value``; every element must pass :func:`check_range`."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number (or array), got {value!r}") from None
    flat = arr.ravel()
    lo_ok = np.ones(flat.shape, bool) if lo is None else (flat > lo if lo_open else flat >= lo)
    hi_ok = np.ones(flat.shape, bool) if hi is None else (flat < hi if hi_open else flat <= hi)
    bad = ~(np.isfinite(flat) & lo_ok & hi_ok)
    if bad.any():
        check_range(name, flat[np.argmax(bad)], lo, hi, lo_open, hi_open)  # raises
    return arr


def _section(section: SectionParams | None) -> SectionParams:
    if section is None:
        return SectionParams()
    if not isinstance(section, SectionParams):
        raise ValueError(f"section must be a SectionParams, got {type(section).__name__}")
    return section


def _resolve_C(C: TheodorsenSpec) -> Callable[[np.ndarray], np.ndarray]:
    """Callable k -> C(k) from ``None``/"exact", "jones", a callable or a constant."""
    if C is None or (isinstance(C, str) and C.lower() in ("exact", "theodorsen")):
        return theodorsen_function
    if isinstance(C, str):
        if C.lower() == "jones":
            return jones_function
        raise ValueError(f"C must be 'exact', 'jones', a callable or a number, got {C!r}")
    if callable(C):
        return lambda k: np.asarray(C(k), dtype=complex)
    try:
        c = complex(C)
    except (TypeError, ValueError):
        raise ValueError(f"C must be 'exact', 'jones', a callable or a number, got {C!r}") from None
    if not (math.isfinite(c.real) and math.isfinite(c.imag)):
        raise ValueError(f"C must be finite, got {c!r}")
    return lambda k: np.full(np.shape(k), c, dtype=complex)


# --------------------------------------------------------------------------- C(k), Wagner


def _C_large(k):
    """C(k) for large k from the asymptotic series of K_nu(z), z = ik (A&S 9.7.2).

    K_nu(z) e^z sqrt(2z/pi) ~ sum_n a_n(nu), a_n = a_{n-1} (4 nu^2 - (2n-1)^2) / (8 n z);
    the common prefactor cancels in K1 / (K0 + K1). Eight terms give full double
    precision for k > 1e4.
    """
    z = 1j * np.asarray(k, dtype=float)
    s0 = np.ones_like(z)
    s1 = np.ones_like(z)
    t0 = np.ones_like(z)
    t1 = np.ones_like(z)
    for n in range(1, 9):
        t0 = t0 * (0.0 - (2 * n - 1) ** 2) / (8 * n * z)
        t1 = t1 * (4.0 - (2 * n - 1) ** 2) / (8 * n * z)
        s0 = s0 + t0
        s1 = s1 + t1
    return s1 / (s0 + s1)


def theodorsen_function(k):
    """Exact Theodorsen lift-deficiency function C(k) = F(k) + i G(k).

    C(k) = H1^(2)(k) / (H1^(2)(k) + i H0^(2)(k)) (Theodorsen 1935, NACA Rep.
    496), with H_n^(2) the Hankel functions of the second kind, for harmonic
    motion e^{i omega t}. It is evaluated in the equivalent form
    C(k) = K1(ik) / (K0(ik) + K1(ik)) with the exponentially scaled modified
    Bessel functions ``scipy.special.kve`` (the scale factor e^{ik} cancels), so
    that it stays finite; below k = 1e-100 the expansion
    C = 1 - pi k/2 + i k (ln(k/2) + gamma) is used and above k = 1e4 the
    asymptotic (Hankel) series of K0 and K1, C = 1/2 - i/(8k) + ...

    Parameters
    ----------
    k : float or array_like
        Reduced frequency omega b / U_inf, k > 0.

    Returns
    -------
    complex or ndarray of complex
        C(k); C -> 1 as k -> 0+ and C -> 1/2 as k -> infinity.

    Raises
    ------
    ValueError
        If any k is not finite or not positive.
    """
    k = _check_array("k", k, 0.0, None, lo_open=True)
    kk = np.clip(k, _K_TINY, _K_LARGE)
    z = 1j * kk
    k1 = kve(1, z)
    out = k1 / (kve(0, z) + k1)
    large = k > _K_LARGE
    if np.any(large):
        kl = k[large] if k.ndim else k
        asym = _C_large(kl)
        if k.ndim:
            out[large] = asym
        else:
            out = asym
    tiny = k < _K_TINY
    if np.any(tiny):
        kt = k[tiny] if k.ndim else k
        small = 1.0 - 0.5 * np.pi * kt + 1j * kt * (np.log(kt / 2.0) + _EULER_GAMMA)
        if k.ndim:
            out[tiny] = small
        else:
            out = small
    return out[()] if np.ndim(out) == 0 else out


def jones_function(k):
    """R. T. Jones' two-term approximation of Theodorsen's function.

    C(k) ~= 1 - 0.165 ik/(ik + 0.0455) - 0.335 ik/(ik + 0.3), the transfer
    function of Jones' Wagner function phi(s) = 1 - 0.165 e^{-0.0455 s} -
    0.335 e^{-0.3 s} (Jones 1940; the form used by Lee, Price & Wong 1999).
    It satisfies C(0) = 1 and C(inf) = 1/2 exactly and differs from the exact
    C(k) by less than about 0.02 in modulus.

    Parameters
    ----------
    k : float or array_like
        Reduced frequency, k > 0.

    Returns
    -------
    complex or ndarray of complex
    """
    k = _check_array("k", k, 0.0, None, lo_open=True)
    ik = 1j * k
    out = 1.0 - sum(A * ik / (ik + b) for A, b in zip(JONES_A, JONES_B, strict=True))
    return out[()] if np.ndim(out) == 0 else out


def _wagner_exact_scalar(s: float) -> float:
    if s == 0.0:
        return 0.5

    def f(k):
        return (theodorsen_function(k).real - 0.5) / k if k > 0 else 0.5

    # finite part with QAWO (sin weight), tail with QAWF; (F - 1/2)/k ~ k^-3 for large k.
    k_split = 50.0
    i1, _ = scipy.integrate.quad(f, 0.0, k_split, weight="sin", wvar=s, limit=400)
    i2, _ = scipy.integrate.quad(f, k_split, np.inf, weight="sin", wvar=s, limlst=100)
    return 0.5 + (2.0 / np.pi) * (i1 + i2)


def wagner_function(s, exact: bool = False):
    """Wagner's indicial lift function phi(s) for a step change of incidence.

    s = U_inf t / b is the distance travelled in semichords. With
    ``exact=False`` Jones' approximation phi(s) = 1 - 0.165 e^{-0.0455 s} -
    0.335 e^{-0.3 s} is returned (Jones 1940). With ``exact=True`` phi is the
    inverse transform of the exact Theodorsen function:

    Since C(k) = phi(0) + int_0^inf phi'(sigma) e^{-ik sigma} d sigma with
    phi(0) = 1/2, the causal function phi' is recovered from the real part
    alone, phi'(s) = (2/pi) int_0^inf (F(k) - 1/2) cos(ks) dk for s > 0, so

        phi(s) = 1/2 + (2/pi) int_0^inf (F(k) - 1/2) sin(ks) / k dk

    (equivalently phi(s) = 1 + (2/pi) int_0^inf G(k) cos(ks) / k dk;
    Bisplinghoff, Ashley & Halfman 1955, Sec. 5-6). The integral is computed by
    Fourier quadrature (``scipy.integrate.quad`` with a sine weight).

    Parameters
    ----------
    s : float or array_like
        Reduced time, s >= 0.
    exact : bool
        Exact (numerical, ~1e-8 accurate) instead of Jones' approximation.

    Returns
    -------
    float or ndarray
        phi(s): 1/2 at s = 0, rising monotonically towards 1.
    """
    s = _check_array("s", s, 0.0, None)
    if exact:
        out = np.vectorize(_wagner_exact_scalar, otypes=[float])(s)
    else:
        out = 1.0 - sum(A * np.exp(-b * s) for A, b in zip(JONES_A, JONES_B, strict=True))
    return out[()] if np.ndim(out) == 0 else out


# --------------------------------------------------------------------------- Appendix B


def _C_values(k: np.ndarray, C: TheodorsenSpec) -> np.ndarray:
    return np.asarray(_resolve_C(C)(k), dtype=complex)


def lift_coefficient_plunge(k, C: TheodorsenSpec = None):
    """Lift coefficient per unit plunge amplitude, Zhao & Hu (2004) Eqs. (B.1)-(B.3).

    For the harmonic plunge h/b = h0 e^{ik tau'} (h positive down, tau' =
    U_inf t / b) the lift coefficient C_L = L / (rho U_inf^2 b) = L / (1/2 rho
    U_inf^2 c) is C_L = C_h e^{ik tau'} with

        C_h / h0 = -pi k^2 L_h,    L_h = 1 - 2 i C(k) / k    (B.2, B.3),

    which is Theodorsen's lift pi (s^2 h + 2 C s h) at s = ik, U = 1 (checked
    in the tests; the printed formulas are consistent with Theodorsen 1935).

    Parameters
    ----------
    k : float or array_like
        Reduced frequency, k > 0.
    C : None, "exact", "jones", callable or complex
        Lift-deficiency function (default: exact :func:`theodorsen_function`).

    Returns
    -------
    complex or ndarray of complex
    """
    k = _check_array("k", k, 0.0, None, lo_open=True)
    Ck = _C_values(k, C)
    L_h = 1.0 - 2j * Ck / k
    out = -np.pi * k**2 * L_h
    return out[()] if np.ndim(out) == 0 else out


def lift_coefficient_pitch(k, a: float, C: TheodorsenSpec = None):
    """Lift coefficient per unit pitch amplitude, Zhao & Hu (2004) Eqs. (B.1), (B.2), (B.4).

    For alpha = alpha0 e^{ik tau'} about the elastic axis at a semichords
    behind mid-chord, C_L = C_alpha e^{ik tau'} with

        C_alpha / alpha0 = pi k^2 ((1/2 + a) L_h - L_alpha),
        L_h = 1 - 2 i C / k,   L_alpha = 1/2 - i (1 + 2 C) / k - 2 C / k^2   (B.4).

    This equals Theodorsen's pi (ik + a k^2 + 2 C (1 + (1/2 - a) ik)) and tends
    to the quasi-steady 2 pi per radian as k -> 0.

    Parameters
    ----------
    k : float or array_like
        Reduced frequency, k > 0.
    a : float
        Elastic-axis position from mid-chord in semichords, -1 < a < 1.
    C : None, "exact", "jones", callable or complex
        Lift-deficiency function (default: exact).

    Returns
    -------
    complex or ndarray of complex
    """
    k = _check_array("k", k, 0.0, None, lo_open=True)
    a = check_range("a", a, -1.0, 1.0, lo_open=True, hi_open=True)
    Ck = _C_values(k, C)
    L_h = 1.0 - 2j * Ck / k
    L_alpha = 0.5 - 1j * (1.0 + 2.0 * Ck) / k - 2.0 * Ck / k**2
    out = np.pi * k**2 * ((0.5 + a) * L_h - L_alpha)
    return out[()] if np.ndim(out) == 0 else out


# --------------------------------------------------------------------------- aero matrices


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
    right-hand side of the dimensionless structural equation, with l, m
    Theodorsen's lift and moment (module docstring). Q = s^2 Q2 + U s Q1(C) +
    U^2 Q0(C) with, for f = 1/(mu r_alpha^2) and e = 1/2 - a,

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


# --------------------------------------------------------------------------- V-g


def _vg_eigs(sec: SectionParams, k: float, Cf) -> np.ndarray:
    """lambda = (1 + ig)/omega^2 at reduced frequency k: (M - Qt) u = lambda K u.

    With s = i omega and U = omega/k, Q = -omega^2 Qt(k), Qt = Q2 - (i/k) Q1 -
    Q0/k^2, so M u'' + (1 + ig) K u = Q u becomes (1 + ig) K u = omega^2 (M - Qt) u.
    """
    Q2, Q1, Q0 = aero_matrix_parts(sec, complex(Cf(np.asarray(k))))
    Qt = Q2 - (1j / k) * Q1 - Q0 / k**2
    A = mass_matrix(sec) - Qt
    K = linear_stiffness_matrix(sec)
    return scipy.linalg.eigvals(A, K)


def _lam_to_vg(lam, k):
    lam = np.asarray(lam)
    with np.errstate(divide="ignore", invalid="ignore"):
        re = lam.real
        omega = np.where(re > 0, 1.0 / np.sqrt(np.where(re > 0, re, 1.0)), np.nan)
        g = np.where(re > 0, lam.imag / np.where(re != 0, re, 1.0), np.nan)
    return omega, g, omega / k


def vg_curves(section: SectionParams | None = None, C: TheodorsenSpec = "exact", k=None) -> dict:
    """V-g curves of the two modes over a grid of reduced frequencies.

    For harmonic motion s = i omega (omega in units of omega_alpha) and
    U = omega/k the aerodynamic matrix is Q = -omega^2 Qt(k) and the flutter
    equation with artificial structural damping g is

        (1 + i g) K_bar u = omega^2 (M_bar - Qt(k)) u,

    a generalised eigenproblem (M_bar - Qt) u = lambda K_bar u with
    lambda = (1 + i g)/omega^2: omega = 1/sqrt(Re lambda), g = Im lambda/Re lambda
    (g > 0: the damping needed for neutral motion is positive, i.e. the
    undamped system is unstable). The modes are tracked through the grid (in
    the given order) by continuity of lambda.

    Parameters
    ----------
    section : SectionParams, optional
        Default: the case of Zhao & Hu (2004).
    C : "exact", "jones", callable or complex
    k : array_like, optional
        Reduced frequencies, > 0; default 600 points geometrically from 2 down
        to 0.005 (increasing U).

    Returns
    -------
    dict
        ``k`` (n_k,), and (n_k, 2) arrays ``U``, ``frequency`` (omega/omega_alpha),
        ``damping`` (g), ``lambda`` (complex).
    """
    sec = _section(section)
    Cf = _resolve_C(C)
    k = np.geomspace(2.0, 0.005, 600) if k is None else _check_array("k", k, 0.0, None, True)
    k = np.atleast_1d(k).astype(float)
    lam = np.empty((k.size, 2), dtype=complex)
    prev = None
    for i, kk in enumerate(k):
        ev = _vg_eigs(sec, kk, Cf)
        if prev is None:
            ev = ev[np.argsort(-ev.real)]  # mode 0: largest Re lambda = lowest frequency
        else:
            d_same = abs(ev[0] - prev[0]) + abs(ev[1] - prev[1])
            d_swap = abs(ev[1] - prev[0]) + abs(ev[0] - prev[1])
            if d_swap < d_same:
                ev = ev[::-1]
        lam[i] = ev
        prev = ev
    omega, g, U = _lam_to_vg(lam, k[:, None])
    return {"k": k, "U": U, "frequency": omega, "damping": g, "lambda": lam}


def vg_flutter(
    section: SectionParams | None = None,
    C: TheodorsenSpec = "exact",
    k_range: tuple[float, float] = (2.0, 0.005),
    n_k: int = 600,
) -> dict:
    """Linear flutter point by the V-g method.

    The V-g curves (:func:`vg_curves`) are computed on ``n_k`` reduced
    frequencies spaced geometrically over ``k_range``; the first crossing (in
    U) of g from negative to positive as U increases is refined with
    ``scipy.optimize.brentq`` in k (xtol 1e-13), the mode being followed by
    continuity from the bracket.

    Parameters
    ----------
    section : SectionParams, optional
    C : "exact", "jones", callable or complex
    k_range : (float, float)
        Reduced-frequency interval, both > 0.
    n_k : int
        Grid size, >= 10.

    Returns
    -------
    dict
        ``speed`` U_F, ``frequency`` omega_F/omega_alpha, ``k`` k_F, ``mode``
        (0 or 1, ordered by frequency at the first k) and ``curves`` (the
        output of :func:`vg_curves`).

    Raises
    ------
    RuntimeError
        If no crossing is found in ``k_range``.
    """
    sec = _section(section)
    Cf = _resolve_C(C)
    k0 = check_range("k_range[0]", k_range[0], 0.0, None, lo_open=True)
    k1 = check_range("k_range[1]", k_range[1], 0.0, None, lo_open=True)
    n_k = int(check_range("n_k", n_k, 10, 1e6))
    k = np.geomspace(max(k0, k1), min(k0, k1), n_k)  # decreasing k ~ increasing U
    cur = vg_curves(sec, Cf, k)
    U, g, lam = cur["U"], cur["damping"], cur["lambda"]
    best = None
    for j in range(2):
        for i in range(n_k - 1):
            g0, g1, u0, u1 = g[i, j], g[i + 1, j], U[i, j], U[i + 1, j]
            if not np.all(np.isfinite([g0, g1, u0, u1])):
                continue
            up = (g0 < 0.0 <= g1) and u1 > u0
            down = (g1 < 0.0 <= g0) and u0 > u1
            if (up or down) and (best is None or min(u0, u1) < best[0]):
                best = (min(u0, u1), i, j)
    if best is None:
        raise RuntimeError(f"no V-g flutter crossing found for k in {k_range}")
    _, i, j = best
    ka, kb = k[i], k[i + 1]
    la, lb = lam[i, j], lam[i + 1, j]

    def mode_lambda(kk):
        t = np.log(kk / ka) / np.log(kb / ka)
        guess = la + t * (lb - la)
        ev = _vg_eigs(sec, kk, Cf)
        return ev[np.argmin(abs(ev - guess))]

    def gfun(kk):
        lm = mode_lambda(kk)
        return lm.imag / lm.real

    kF = scipy.optimize.brentq(gfun, kb, ka, xtol=1e-13, rtol=4 * np.finfo(float).eps)
    lm = mode_lambda(kF)
    omega = 1.0 / math.sqrt(lm.real)
    return {"speed": omega / kF, "frequency": omega, "k": kF, "mode": j, "curves": cur}


# --------------------------------------------------------------------------- p-k


def _pk_roots(sec: SectionParams, U: float, C: complex) -> np.ndarray:
    """The 4 roots p of (p^2 (M - Q2) - U p Q1 + K - U^2 Q0) u = 0 for fixed C.

    Linearised with z = [u; p u]: [[0, I], [-(K - U^2 Q0), U Q1]] z =
    p [[I, 0], [0, M - Q2]] z.
    """
    Q2, Q1, Q0 = aero_matrix_parts(sec, C)
    M = mass_matrix(sec)
    K = linear_stiffness_matrix(sec)
    Z, I2 = np.zeros((2, 2)), np.eye(2)
    A = np.block([[Z, I2], [-(K - U * U * Q0), U * Q1]])
    B = np.block([[I2, Z], [Z, M - Q2]])
    return scipy.linalg.eigvals(A, B)


def pk_eigenvalue(
    section: SectionParams | None,
    U: float,
    p0: complex,
    C: TheodorsenSpec = "exact",
    tol: float = 1e-12,
    max_iter: int = 200,
) -> complex:
    """One converged p-k eigenvalue at speed U, starting from the guess ``p0``.

    Iterates p_{n+1} = the root closest to p_n of the quadratic eigenproblem
    (p^2 M_bar + K_bar - Q(p, U, C(k_n))) u = 0, k_n = |Im p_n| / U (the
    quadratic problem is linearised to a 4x4 generalised eigenproblem), until
    |p_{n+1} - p_n| < tol.

    Parameters
    ----------
    section : SectionParams or None
    U : float
        Reduced velocity, > 0.
    p0 : complex
        Starting guess (tau time; Im p0 > 0 for the oscillatory root).
    C : "exact", "jones", callable or complex
    tol : float
        Convergence tolerance on |delta p|.
    max_iter : int

    Returns
    -------
    complex
        p = sigma + i omega in units of omega_alpha.

    Raises
    ------
    RuntimeError
        If the iteration does not converge.
    """
    sec = _section(section)
    U = check_range("U", U, 0.0, None, lo_open=True)
    Cf = _resolve_C(C)
    p = complex(p0)
    for _ in range(max_iter):
        kk = max(abs(p.imag) / U, _K_TINY)
        roots = _pk_roots(sec, U, complex(Cf(np.asarray(kk))))
        p_new = roots[np.argmin(abs(roots - p))]
        if abs(p_new - p) < tol:
            return complex(p_new)
        p = p_new
    raise RuntimeError(f"p-k iteration did not converge at U = {U:g} (last p = {p})")


def _structural_guesses(sec: SectionParams) -> np.ndarray:
    """i omega of the in-vacuo modes with the apparent mass, ascending."""
    lam = scipy.linalg.eigvals(
        linear_stiffness_matrix(sec), mass_matrix(sec) - aero_matrix_parts(sec, 1.0)[0]
    ).real
    return 1j * np.sqrt(np.sort(lam))


def pk_curves(section: SectionParams | None = None, C: TheodorsenSpec = "exact", U=None) -> dict:
    """p-k root loci of the two modes over increasing speeds.

    Each mode starts at the lowest speed from its in-vacuo frequency (with
    apparent mass) and is continued along the speed grid, each point converged
    by :func:`pk_eigenvalue` from the linear extrapolation of the previous two.

    Parameters
    ----------
    section : SectionParams, optional
    C : "exact", "jones", callable or complex
    U : array_like, optional
        Increasing reduced velocities > 0; default 0.1 ... 10 in 100 steps.

    Returns
    -------
    dict
        ``U`` (n_U,), and (n_U, 2) arrays ``p`` (complex), ``frequency`` (Im p),
        ``damping`` (Re p), ``damping_ratio`` (-Re p / |p|) and ``k`` (Im p / U).
    """
    sec = _section(section)
    U = np.linspace(0.1, 10.0, 100) if U is None else _check_array("U", U, 0.0, None, True)
    U = np.atleast_1d(U).astype(float)
    if U.size > 1 and np.any(np.diff(U) <= 0):
        raise ValueError("U must be strictly increasing")
    P = np.empty((U.size, 2), dtype=complex)
    start = _structural_guesses(sec)
    for j in range(2):
        for i, u in enumerate(U):
            if i == 0:
                guess = start[j]
            elif i == 1:
                guess = P[0, j]
            else:
                guess = P[i - 1, j] + (P[i - 1, j] - P[i - 2, j]) * (u - U[i - 1]) / (U[i - 1] - U[i - 2])
            P[i, j] = pk_eigenvalue(sec, u, guess, C)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = -P.real / np.abs(P)
    return {
        "U": U,
        "p": P,
        "frequency": P.imag,
        "damping": P.real,
        "damping_ratio": ratio,
        "k": P.imag / U[:, None],
    }


def pk_flutter(
    section: SectionParams | None = None,
    C: TheodorsenSpec = "exact",
    U_range: tuple[float, float] = (0.5, 10.0),
    n_U: int = 40,
) -> dict:
    """Linear flutter point by the p-k method.

    The p-k loci (:func:`pk_curves`) are computed on ``n_U`` speeds over
    ``U_range``; the lowest speed at which Re p of a mode changes from negative
    to positive is refined by ``scipy.optimize.brentq`` on U (xtol 1e-11),
    each evaluation converging p to 1e-12 from the interpolated bracket.
    At Re p = 0 the p-k and V-g methods solve the same equation, so their
    flutter points coincide.

    Parameters
    ----------
    section : SectionParams, optional
    C : "exact", "jones", callable or complex
    U_range : (float, float)
        0 < U_min < U_max.
    n_U : int
        Grid size, >= 3.

    Returns
    -------
    dict
        ``speed`` U_F, ``frequency`` omega_F/omega_alpha (Im p), ``k``,
        ``mode`` and ``curves`` (the output of :func:`pk_curves`).

    Raises
    ------
    RuntimeError
        If no crossing is found in ``U_range``.
    """
    sec = _section(section)
    u0 = check_range("U_range[0]", U_range[0], 0.0, None, lo_open=True)
    u1 = check_range("U_range[1]", U_range[1], u0, None, lo_open=True)
    n_U = int(check_range("n_U", n_U, 3, 1e6))
    U = np.linspace(u0, u1, n_U)
    cur = pk_curves(sec, C, U)
    P = cur["p"]
    best = None
    for j in range(2):
        idx = np.nonzero((P.real[:-1, j] < 0.0) & (P.real[1:, j] >= 0.0))[0]
        if idx.size and (best is None or idx[0] < best[0]):
            best = (idx[0], j)
    if best is None:
        raise RuntimeError(f"no p-k flutter crossing found for U in {U_range}")
    i, j = best
    Ua, Ub, pa, pb = U[i], U[i + 1], P[i, j], P[i + 1, j]

    def p_at(u):
        guess = pa + (pb - pa) * (u - Ua) / (Ub - Ua)
        return pk_eigenvalue(sec, u, guess, C)

    UF = scipy.optimize.brentq(lambda u: p_at(u).real, Ua, Ub, xtol=1e-11, rtol=4 * np.finfo(float).eps)
    pF = p_at(UF)
    return {"speed": UF, "frequency": pF.imag, "k": pF.imag / UF, "mode": j, "curves": cur}


def flutter_summary(section: SectionParams | None = None) -> dict:
    """Flutter speed and frequency by V-g and p-k (exact C) and by V-g with Jones' C.

    Parameters
    ----------
    section : SectionParams, optional

    Returns
    -------
    dict
        ``{"vg": {"speed", "frequency"}, "pk": {...}, "vg_jones": {...}}``,
        speeds in U_inf/(omega_alpha b), frequencies in omega/omega_alpha.
    """
    sec = _section(section)
    out = {}
    for key, res in (
        ("vg", vg_flutter(sec, "exact")),
        ("pk", pk_flutter(sec, "exact")),
        ("vg_jones", vg_flutter(sec, "jones")),
    ):
        out[key] = {"speed": res["speed"], "frequency": res["frequency"]}
    return out


def lift_coefficient_gust(k, C: TheodorsenSpec = None):
    """Lift coefficient per unit uniform (long-wavelength) gust g = w_g/U_inf = e^{ik tau'}.

    A vertical gust w_g, positive up and uniform over the chord, is a
    plunge velocity: L = pi rho b^2 dw_g/dt + 2 pi rho U_inf b C(k) w_g, so
    C_L / g = i pi k + 2 pi C(k). Its step response is the Wagner function:
    C_L(tau') = 2 pi phi(tau') for tau' > 0 (plus an impulse at tau' = 0).
    """
    k = _check_array("k", k, 0.0, None, lo_open=True)
    out = 1j * np.pi * k + 2 * np.pi * _C_values(k, C)
    return out[()] if np.ndim(out) == 0 else out


__all__.append("lift_coefficient_gust")
