"""Theodorsen's frequency-domain aerodynamics: the analytic reference functions.

This module is the analytical reference against which the vortex-lattice
reduced-order model is checked (exact thin-aerofoil theory of Theodorsen 1935
instead of the discrete vortex lattice). The classical flutter solvers built on
it are in :mod:`airfoil_rom.flutter_equation` (the aero matrix), :mod:`airfoil_rom.vg_method`,
:mod:`airfoil_rom.pk_method` and :mod:`airfoil_rom.classical_flutter` (the summary).

Contents

* :func:`theodorsen_function` - the exact lift-deficiency function
  C(k) = H1^(2)(k) / (H1^(2)(k) + i H0^(2)(k)) (Theodorsen 1935);
  :func:`jones_function` and :func:`wagner_function` - R. T. Jones' two-term
  approximation and the Wagner step response (exact or Jones);
* :func:`lift_coefficient_plunge`, :func:`lift_coefficient_pitch` - the lift
  coefficients per unit amplitude of Zhao & Hu (2004), Appendix B, Eqs.
  (B.1)-(B.4);
* :func:`lift_coefficient_gust` - the lift per unit uniform gust.
* :func:`flap_t_functions`, :func:`theodorsen_loads` - Theodorsen's flap functions T1-T14
  and his lift, moment about the elastic axis and hinge moment per unit plunge, pitch or
  trailing-edge flap angle (NACA Report 496);
* :func:`sears_function`, :func:`lift_coefficient_sears` - the lift of a convected sinusoidal
  gust; :func:`kussner_function` - the sharp-edged gust's indicial lift (exact by Fourier
  inversion of Sears' function, or the exponential approximations).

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
Y. H. Zhao, H. Y. Hu, "Aeroelastic analysis of a non-linear airfoil based on
unsteady vortex lattice model", J. Sound Vib. 276 (2004) 491-510, Appendix B.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.integrate
from scipy.special import j0, j1, kve

from .parameters import SectionParams, check_parameter, check_range

__all__ = [
    "theodorsen_function",
    "jones_function",
    "wagner_function",
    "lift_coefficient_plunge",
    "lift_coefficient_pitch",
    "lift_coefficient_gust",
    "flap_t_functions",
    "theodorsen_loads",
    "sears_function",
    "lift_coefficient_sears",
    "kussner_function",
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
    a = check_parameter("a", a)
    Ck = _C_values(k, C)
    L_h = 1.0 - 2j * Ck / k
    L_alpha = 0.5 - 1j * (1.0 + 2.0 * Ck) / k - 2.0 * Ck / k**2
    out = np.pi * k**2 * ((0.5 + a) * L_h - L_alpha)
    return out[()] if np.ndim(out) == 0 else out


# --------------------------------------------------------------------------- gust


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


# --------------------------------------------------------------------------- flap (NACA Report 496)


def flap_t_functions(hinge: float, a: float = 0.0) -> dict[str, float]:
    """Theodorsen's flap functions T1 ... T14 for a hinge at c = ``hinge`` semichords aft of mid-chord.

    Theodorsen (1935, NACA Report 496, Eqs. in Section "Forces and moments"; also Bisplinghoff,
    Ashley & Halfman 1955, Sec. 5-6, and Fung 1955, Sec. 6.9), with s = sqrt(1 - c^2) and
    A = arccos c (the flap is -1 < c < x < 1):

        T1  = -s (2 + c^2)/3 + c A
        T2  = c (1 - c^2) - s (1 + c^2) A + c A^2
        T3  = -(1/8 + c^2) A^2 + c s A (7 + 2 c^2)/4 - (1 - c^2)(5 c^2 + 4)/8
        T4  = -A + c s
        T5  = -(1 - c^2) - A^2 + 2 c s A
        T6  = T2
        T7  = -(1/8 + c^2) A + c s (7 + 2 c^2)/8
        T8  = -s (2 c^2 + 1)/3 + c A
        T9  = (s^3/3 + a T4)/2
        T10 = s + A
        T11 = A (1 - 2 c) + s (2 - c)
        T12 = s (2 + c) - A (2 c + 1)
        T13 = (-T7 - (c - a) T1)/2
        T14 = 1/16 + a c/2

    T9, T13 and T14 depend on the elastic-axis position ``a``. In thin-airfoil terms, with the
    Glauert angle of the hinge cos(theta_h) = -c, T10 = pi - theta_h + sin(theta_h): the steady
    flap lift is c_l/beta = 2 T10.
    """
    c = check_parameter("flap_hinge", hinge)
    a = check_parameter("a", a)
    s = math.sqrt(1.0 - c * c)
    A = math.acos(c)
    T = {}
    T[1] = -s * (2.0 + c * c) / 3.0 + c * A
    T[2] = c * (1.0 - c * c) - s * (1.0 + c * c) * A + c * A * A
    T[3] = (
        -(0.125 + c * c) * A * A
        + 0.25 * c * s * A * (7.0 + 2.0 * c * c)
        - 0.125 * (1.0 - c * c) * (5.0 * c * c + 4.0)
    )
    T[4] = -A + c * s
    T[5] = -(1.0 - c * c) - A * A + 2.0 * c * s * A
    T[6] = T[2]
    T[7] = -(0.125 + c * c) * A + 0.125 * c * s * (7.0 + 2.0 * c * c)
    T[8] = -s * (2.0 * c * c + 1.0) / 3.0 + c * A
    T[9] = 0.5 * (s**3 / 3.0 + a * T[4])
    T[10] = s + A
    T[11] = A * (1.0 - 2.0 * c) + s * (2.0 - c)
    T[12] = s * (2.0 + c) - A * (2.0 * c + 1.0)
    T[13] = 0.5 * (-T[7] - (c - a) * T[1])
    T[14] = 1.0 / 16.0 + 0.5 * a * c
    return {f"T{n}": float(v) for n, v in T.items()}


def _C_values0(k: np.ndarray, C: TheodorsenSpec) -> np.ndarray:
    """C(k) with the limit C(0) = 1 at k = 0 (the quasi-steady case)."""
    out = np.ones(np.shape(k), dtype=complex)
    pos = k > 0
    if np.any(pos):
        out[pos] = _C_values(k[pos], C)
    return out


def theodorsen_loads(k, motion: str = "flap", a: float = -0.5, hinge: float = 0.6, C: TheodorsenSpec = None):
    """Theodorsen's lift, moment about the elastic axis and flap hinge moment per unit amplitude.

    For h_bar = h/b (positive down), alpha (nose up, about the elastic axis a) or the flap angle
    beta (trailing edge down, hinge at c = ``hinge``) ~ e^{i k tau'}, tau' = U_inf t / b, returns
    {"cl", "cm", "ch"} (complex, per unit amplitude) with

        c_l = L / (1/2 rho U^2 c)        (lift, up),
        c_m = M_alpha / (1/2 rho U^2 c^2) (about the elastic axis, nose up),
        c_h = M_beta / (1/2 rho U^2 c^2)  (about the hinge, trailing edge down).

    Theodorsen (1935, NACA Report 496, with his P = -L positive down; the same terms in
    Bisplinghoff, Ashley & Halfman 1955, Sec. 5-6, and Fung 1955, Sec. 6.9), written with
    b = U_inf = rho = 1 and ' = d/dtau' (= i k):

        Q   = h' + alpha + (1/2 - a) alpha' + T10 beta / pi + T11 beta' / (2 pi)
        L   = pi [h'' + alpha' - a alpha'' - T4 beta' / pi - T1 beta'' / pi] + 2 pi C Q
        M_a = pi [a h'' - (1/2 - a) alpha' - (1/8 + a^2) alpha''] - (T4 + T10) beta
              + (-T1 + T8 + (c - a) T4 - T11/2) beta' + (T7 + (c - a) T1) beta''
              + 2 pi (a + 1/2) C Q
        M_b = T1 h'' + (2 T9 + T1 - (a - 1/2) T4) alpha' - 2 T13 alpha''
              - (T5 - T4 T10) beta / pi + T4 T11 beta' / (2 pi) + T3 beta'' / pi - T12 C Q

    and c_l = L, c_m = M_a / 2, c_h = M_b / 2. At k = 0 (accepted here, C(0) = 1) these are the
    thin-airfoil values: c_l/beta = 2 T10, c_m/beta = a T10 - T4/2,
    c_h/beta = -(T5 - T4 T10 + T10 T12)/(2 pi).

    Parameters
    ----------
    k : float or array_like, k >= 0.
    motion : ``"plunge"``, ``"pitch"`` or ``"flap"``.
    a : elastic-axis position from mid-chord in semichords, -1 < a < 1.
    hinge : hinge position c from mid-chord in semichords, -1 < c < 1.
    C : lift-deficiency function as for :func:`lift_coefficient_plunge`.
    """
    k = _check_array("k", k, 0.0, None)
    a = check_parameter("a", a)
    T = flap_t_functions(hinge, a)
    c = float(hinge)
    pi = np.pi
    kk = np.atleast_1d(k)
    s = 1j * kk
    Ck = _C_values0(kk, C)
    if motion == "plunge":
        Q = s
        L = pi * s**2
        Ma = pi * a * s**2
        Mb = T["T1"] * s**2
    elif motion == "pitch":
        Q = 1.0 + (0.5 - a) * s
        L = pi * (s - a * s**2)
        Ma = pi * (-(0.5 - a) * s - (0.125 + a * a) * s**2)
        Mb = (2 * T["T9"] + T["T1"] - (a - 0.5) * T["T4"]) * s - 2 * T["T13"] * s**2
    elif motion == "flap":
        Q = T["T10"] / pi + T["T11"] / (2 * pi) * s
        L = -T["T4"] * s - T["T1"] * s**2
        Ma = (
            -(T["T4"] + T["T10"])
            + (-T["T1"] + T["T8"] + (c - a) * T["T4"] - 0.5 * T["T11"]) * s
            + (T["T7"] + (c - a) * T["T1"]) * s**2
        )
        Mb = -(T["T5"] - T["T4"] * T["T10"]) / pi + T["T4"] * T["T11"] / (2 * pi) * s + T["T3"] / pi * s**2
    else:
        raise ValueError(f"motion must be 'plunge', 'pitch' or 'flap', got {motion!r}")
    cl = L + 2 * pi * Ck * Q
    cm = 0.5 * (Ma + 2 * pi * (a + 0.5) * Ck * Q)
    ch = 0.5 * (Mb - T["T12"] * Ck * Q)
    out = {"cl": cl, "cm": cm, "ch": ch}
    if np.ndim(k) == 0:
        return {key: complex(v[0]) for key, v in out.items()}
    return out


# --------------------------------------------------------------------------- convected gust


def sears_function(k):
    """Sears' function S(k) = C(k) (J0(k) - i J1(k)) + i J1(k).

    W. R. Sears, "Some aspects of non-stationary airfoil theory and its practical application",
    J. Aeronaut. Sci. 8 (1941) 104-108; Bisplinghoff, Ashley & Halfman 1955, Sec. 5-7.

    The lift of the sinusoidal vertical gust w = w0 e^{i k (tau' - x)} convected at U_inf and
    referred to the mid-chord x = 0 is L = 2 pi rho U_inf b w0 S(k) e^{i k tau'}. S(0) = 1 and,
    for large k, S ~ e^{i (k - pi/4)} / sqrt(2 pi k), so that S(k) e^{-ik}, the form referred to
    the leading edge, has a phase tending to -pi/4.
    """
    k = _check_array("k", k, 0.0, None)
    kk = np.atleast_1d(k)
    out = np.ones(kk.shape, dtype=complex)
    pos = kk > 0
    if np.any(pos):
        kp = kk[pos]
        J0, J1 = j0(kp), j1(kp)
        out[pos] = theodorsen_function(kp) * (J0 - 1j * J1) + 1j * J1
    return out[0] if np.ndim(k) == 0 else out


def lift_coefficient_sears(k, reference: str = "leading_edge"):
    """C_L per unit convected sinusoidal gust g = w_g / U_inf, positive up.

    ``reference="leading_edge"``: the gust is g = e^{i k tau'} at the leading edge, so it is
    e^{i k (tau' - (x + 1))} at x; C_L / g = 2 pi S(k) e^{-ik}. ``reference="mid_chord"``:
    g = e^{i k tau'} at the mid-chord; C_L / g = 2 pi S(k).
    """
    S = sears_function(k)
    if reference == "leading_edge":
        return 2 * np.pi * S * np.exp(-1j * np.asarray(k, dtype=float))
    if reference == "mid_chord":
        return 2 * np.pi * S
    raise ValueError(f"reference must be 'leading_edge' or 'mid_chord', got {reference!r}")


#: Kussner-function approximations psi(s) = 1 - sum A_i e^{-b_i s}: the two-term form of Sears &
#: Sparks (1941) and a three-term fit (accuracy of both measured against the exact psi in the tests).
KUSSNER_SEARS_SPARKS = ((0.5, 0.13), (0.5, 1.0))
KUSSNER_THREE_TERM = ((0.236, 0.058), (0.513, 0.364), (0.171, 2.42))


def _kussner_exact_scalar(s: float) -> float:
    if s == 0.0:
        return 0.0

    # psi(s) = (2/pi) int_0^inf Re[S(k) e^{-ik}] sin(ks)/k dk; the singular 1/k at k = 0 is taken
    # out with Re = 1/(1 + k^2), whose part is 1 - e^{-s} exactly.
    def f(k):
        if k == 0.0:
            k = 1e-12
        return ((sears_function(k) * np.exp(-1j * k)).real - 1.0 / (1.0 + k * k)) / k

    k_split = 50.0
    i1, _ = scipy.integrate.quad(f, 0.0, k_split, weight="sin", wvar=s, limit=400)
    i2, _ = scipy.integrate.quad(f, k_split, np.inf, weight="sin", wvar=s, limlst=100)
    return 1.0 - math.exp(-s) + (2.0 / np.pi) * (i1 + i2)


def kussner_function(s, approximation: str = "exact"):
    """Kussner's function psi(s): the lift of a sharp-edged gust, C_L = 2 pi g psi(s).

    s = U_inf t / b is the distance (in semichords) the gust front has travelled past the leading
    edge. ``"exact"``: the inverse Fourier transform of the leading-edge Sears function,

        psi(s) = (2/pi) int_0^inf Re[S(k) e^{-ik}] sin(k s) / k dk,

    since 2 pi S(k) e^{-ik} is the transform of C_L'(s) (psi(0) = 0, causal), computed by
    Fourier quadrature as :func:`wagner_function` does. ``"sears_sparks"``:
    1 - 0.5 e^{-0.13 s} - 0.5 e^{-s} (Sears & Sparks 1941). ``"three_term"``: 1 - 0.236 e^{-0.058 s}
    - 0.513 e^{-0.364 s} - 0.171 e^{-2.42 s}. Their errors against the exact function are measured
    in the tests (tests/test_convected_gust_aero.py).
    """
    s = _check_array("s", s, 0.0, None)
    if approximation == "exact":
        out = np.vectorize(_kussner_exact_scalar, otypes=[float])(s)
    elif approximation in ("sears_sparks", "three_term"):
        terms = KUSSNER_SEARS_SPARKS if approximation == "sears_sparks" else KUSSNER_THREE_TERM
        out = 1.0 - sum(A * np.exp(-b * s) for A, b in terms)
    else:
        raise ValueError(
            f"approximation must be 'exact', 'sears_sparks' or 'three_term', got {approximation!r}"
        )
    return out[()] if np.ndim(out) == 0 else out
