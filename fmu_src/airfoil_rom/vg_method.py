"""The V-g method of classical flutter: the artificial damping that makes harmonic motion possible.

The V-g (U-g, "k") method of Theodorsen (1935) in the form of Smilg & Wasserman (1942) and
Bisplinghoff, Ashley & Halfman (1955, Sec. 9-6): an artificial structural damping g makes
harmonic motion possible at every reduced frequency k, and flutter is where the g needed is
zero. :func:`vg_curves` gives the two branches over k, :func:`vg_flutter` the flutter point.
The matrices are those of :mod:`airfoil_rom.flutter_equation`; the branches are followed by
continuity (:mod:`airfoil_rom.branch_tracking`), and the flutter point is the lowest speed at
which the damping of a branch crosses zero, bracketed on the tracked points with the
package's one sign-change scan (:func:`airfoil_rom.flutter.sign_changes`) and refined by
Brent's method.

Viscous structural damping (``SectionParams.zeta_h``/``zeta_alpha``, the matrix C_bar of
:func:`airfoil_rom.flutter_equation.structural_matrices`). The method assumes harmonic motion
and finds the artificial (hysteretic) damping g that makes it possible, (1 + i g) K_bar. A
viscous force at frequency omega is i omega C_bar u; per mode it is the hysteretic damping
g_i = 2 zeta_i omega / omega_i (viscous and structural damping are equivalent at one
frequency, g = 2 zeta where omega = omega_i). Here the viscous term is put in exactly at the
frequency of each root: at every k the branch solves
(M_bar - Qt(k) - i (omega_alpha/omega) C_bar) u = lambda K_bar u with
omega = omega_alpha / sqrt(Re lambda) taken from its own eigenvalue, a fixed-point iteration
per k and branch (secant-accelerated). g is then the damping needed in addition to the
viscous damping. At g = 0 the equation is exactly the p-k equation at p = i omega (and the
flutter determinant with i omega C_bar), so the flutter point is exact, and V-g and p-k
(:mod:`airfoil_rom.pk_method`) agree to the root-finding tolerances; away from g = 0 the
curves mix the two damping models, as the undamped V-g curves are not true damping either.
The damped V-g problem is nonlinear in the frequency: its branches are continued one by one,
and two of its solutions can merge and vanish as k varies (a fold, as in the p-k equation),
where the branch is given up (NaN from there on). With zero damping the solver takes its
undamped path unchanged (the results are bit-identical to those without the damping terms).

References
----------
T. Theodorsen, "General theory of aerodynamic instability and the mechanism of
flutter", NACA Report 496 (1935).
B. Smilg, L. S. Wasserman, "Application of three-dimensional flutter theory to
aircraft structures", USAAF Technical Report 4798 (1942).
R. L. Bisplinghoff, H. Ashley, R. L. Halfman, Aeroelasticity, Addison-Wesley
(1955), Sec. 9-6 (the V-g method).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.optimize

from .branch_tracking import ACCEPT, MIN_STEP, extrapolate, march, track_eigenvalues
from .flutter import sign_changes
from .flutter_equation import NoFlutterCrossing, aero_matrix_parts, c_label, structural_matrices
from .parameters import SectionParams, check_range
from .theodorsen import TheodorsenSpec, _check_array, _resolve_C, _section

__all__ = ["vg_curves", "vg_flutter"]


def _vg_matrix(sec: SectionParams, M: np.ndarray, k: float, Cf) -> np.ndarray:
    """M - Qt(k) with Qt = Q2 - (i/k) Q1 - Q0/k^2 (harmonic motion at reduced frequency k)."""
    Q2, Q1, Q0 = aero_matrix_parts(sec, complex(Cf(np.asarray(k))))
    Qt = Q2 - (1j / k) * Q1 - Q0 / k**2
    return M - Qt


def _vg_eig(sec: SectionParams, M: np.ndarray, K: np.ndarray, k: float, Cf):
    """lambda = (1 + ig)/omega^2 and eigenvectors at reduced frequency k: (M - Qt) u = lambda K u.

    With s = i omega and U = omega/k, Q = -omega^2 Qt(k), Qt = Q2 - (i/k) Q1 -
    Q0/k^2, so M u'' + (1 + ig) K u = Q u becomes (1 + ig) K u = omega^2 (M - Qt) u.
    """
    return scipy.linalg.eig(_vg_matrix(sec, M, k, Cf), K)


def _vg_fixed_point(A: np.ndarray, K: np.ndarray, Cd: np.ndarray, lam0: complex, tol: float = 1e-14):
    """V-g eigenvalue with viscous damping at the branch's own frequency, from the guess ``lam0``.

    Solves (A - i w C_bar) u = lambda K u with A = M - Qt(k) and
    w = omega_alpha/omega = sqrt(Re lambda): the viscous force i omega C_bar u
    of harmonic motion, divided by omega^2 like the other terms, evaluated at
    the frequency of the root itself. A scalar fixed point
    r(w) = sqrt(Re lambda(w)) - w = 0 (lambda(w) the eigenvalue of the linear
    problem at w nearest the previous one), iterated from w = sqrt(Re lam0)
    with secant acceleration as in :func:`airfoil_rom.pk_method._pk_solve`. For Re lambda <= 0 (no
    real frequency; NaN on the V-g curves) w = 0 is used, the limit of
    omega -> infinity. Returns (lambda, eigenvector); RuntimeError if it does
    not settle (near a fold of the damped V-g equation, where two of its
    solutions merge: :func:`_vg_track_damped`).
    """
    lam = complex(lam0)
    w = math.sqrt(max(lam.real, 0.0))
    w_prev = r_prev = None
    r = math.inf
    for _ in range(60):
        ev, V = scipy.linalg.eig(A - (1j * w) * Cd, K)
        i = int(np.argmin(abs(ev - lam)))
        lam = complex(ev[i])
        r = math.sqrt(max(lam.real, 0.0)) - w
        if abs(r) <= tol * max(w, 1.0):
            return lam, V[:, i]
        w_next = w + r
        if w_prev is not None and r != r_prev:
            w_sec = w - r * (w - w_prev) / (r - r_prev)
            if w_sec >= 0.0 and abs(w_sec - w) <= 50.0 * abs(r):
                w_next = w_sec
        w_prev, r_prev, w = w, r, w_next
    if abs(r) <= 1e3 * tol * max(w, 1.0):  # stalled at rounding level
        return lam, V[:, i]
    raise RuntimeError(
        f"V-g: the viscous-damping iteration did not converge (last lambda = {lam}, r = {r:.3g})"
    )


def _vg_eig_damped(sec: SectionParams, M, K, Cd, k: float, Cf, pred):
    """The two V-g branches at k with viscous damping, each from its prediction.

    Without a prediction (the start of the tracking) the damping is switched on
    in 20 steps from the undamped roots, so that each root stays on its branch
    even where the damping moves it far (g ~ 2 zeta omega/omega_i is O(1) for
    zeta ~ 0.5).
    """
    A = _vg_matrix(sec, M, k, Cf)
    if pred is None:
        pred = scipy.linalg.eigvals(A, K)
        for t in np.linspace(0.05, 0.95, 19):
            pred = [_vg_fixed_point(A, K, t * Cd, l0)[0] for l0 in pred]
    out = [_vg_fixed_point(A, K, Cd, l0) for l0 in pred]
    return np.array([o[0] for o in out]), np.column_stack([o[1] for o in out])


def _lam_to_vg(lam, k):
    lam = np.asarray(lam)
    with np.errstate(divide="ignore", invalid="ignore"):
        re = lam.real
        omega = np.where(re > 0, 1.0 / np.sqrt(np.where(re > 0, re, 1.0)), np.nan)
        g = np.where(re > 0, lam.imag / np.where(re != 0, re, 1.0), np.nan)
    return omega, g, omega / k


def _vg_track(sec: SectionParams, Cf, k: np.ndarray):
    """V-g branches tracked in log k over the grid ``k``: (k_fine, lambda_fine, at, lost)."""
    M, Cd, K = structural_matrices(sec)
    if not Cd.any():
        x, lam, at = track_eigenvalues(lambda x, pred: _vg_eig(sec, M, K, math.exp(x), Cf), np.log(k))
        return np.exp(x), lam, at, [None, None]
    x, lam, at, lost = _vg_track_damped(sec, M, Cd, K, Cf, np.log(k))
    return np.exp(x), lam, at, lost


def _vg_track_damped(sec: SectionParams, M, Cd, K, Cf, x: np.ndarray):
    """The V-g branches with viscous damping along the log-k grid ``x``: (x_fine, lambda, at, lost).

    With the viscous term at the root's own frequency the V-g problem is
    nonlinear, so each branch is its own fixed point (:func:`_vg_fixed_point`)
    started from its prediction (linear extrapolation of its last two
    points), and a step is halved while a branch's iteration fails or its new
    value is not clearly nearer its own prediction than the other branch's
    (the criterion of :func:`airfoil_rom.branch_tracking.assign_nearest`).
    Unlike the undamped (linear) problem, two solutions of this equation can
    merge and vanish as k varies (a fold, as in the p-k equation): where a
    branch still fails, or lands on the other branch's root, at a step of 1e-6
    of the span it is given up (NaN from there on; ``lost[j]`` is the last k
    it was converged at, None if never).
    """
    lam0 = _vg_eig_damped(sec, M, K, Cd, math.exp(x[0]), Cf, None)[0]
    xs, L, at = [float(x[0])], [lam0[np.argsort(-lam0.real)]], [0]
    span = abs(x[-1] - x[0])
    h_min, h_lost = MIN_STEP * span, 1e-6 * span
    lost: list = [None, None]

    def step(xn, small=False):
        """(lambda at xn, ok, index of a branch that failed or landed on the other's root, or None)."""
        pred = extrapolate(xs, L, xn)
        A = _vg_matrix(sec, M, math.exp(xn), Cf)
        out = np.full(2, complex(np.nan, np.nan))
        for j in range(2):
            if lost[j] is None:
                try:
                    out[j] = _vg_fixed_point(A, K, Cd, pred[j])[0]
                except RuntimeError:
                    return out, False, j
        if lost != [None, None]:
            return out, True, None
        ok = all(abs(out[j] - pred[j]) < ACCEPT * abs(out[1 - j] - pred[j]) for j in range(2))
        same = abs(out[0] - out[1]) <= 1e-9 * (abs(out[0]) + abs(out[1]))
        worse = int(np.argmax(np.abs(out - pred)))
        return out, ok, (worse if same else None)

    march(x, xs, L, at, step, h_min, h_lost, lost, math.exp)  # lost: the last k, from log k
    return np.array(xs), np.array(L), np.array(at), lost


def vg_curves(section: SectionParams | None = None, C: TheodorsenSpec = "exact", k=None) -> dict:
    """V-g curves of the two modes over a grid of reduced frequencies.

    For harmonic motion s = i omega (omega in units of omega_alpha) and
    U = omega/k the aerodynamic matrix is Q = -omega^2 Qt(k) and the flutter
    equation with artificial structural damping g is (Theodorsen 1935;
    Bisplinghoff, Ashley & Halfman 1955, Sec. 9-6)

        (1 + i g) K_bar u = omega^2 (M_bar - Qt(k)) u,

    a generalised eigenproblem (M_bar - Qt) u = lambda K_bar u with
    lambda = (1 + i g)/omega^2: omega = 1/sqrt(Re lambda), g = Im lambda/Re lambda
    (g > 0: the damping needed for neutral motion is positive, i.e. the
    undamped system is unstable). With viscous structural damping C_bar
    (``section.zeta_h``, ``zeta_alpha``) each branch solves
    (M_bar - Qt - i (omega_alpha/omega) C_bar) u = lambda K_bar u at its own
    frequency (see the module docstring), and g is the damping needed beyond it;
    NaN from the k on where a damped branch is lost at a fold.
    The branches are followed through the grid
    (in the given order) by continuity with step refinement
    (:mod:`airfoil_rom.branch_tracking`);
    branch 0 has the lowest frequency at the first k.

    Parameters
    ----------
    section : SectionParams, optional
        Default: the case of Zhao & Hu (2004).
    C : "exact", "jones", callable or complex
    k : array_like, optional
        Reduced frequencies, > 0, monotone; default 600 points geometrically
        from 2 down to 0.005 (increasing U).

    Returns
    -------
    dict
        ``k`` (n_k,), and (n_k, 2) arrays ``U``, ``frequency`` (omega/omega_alpha),
        ``damping`` (g), ``lambda`` (complex).
    """
    sec = _section(section)
    Cf = _resolve_C(C)
    k = np.geomspace(2.0, 0.005, 600) if k is None else _check_array("k", k, 0.0, None, True)
    k = np.atleast_1d(k).astype(float).ravel()
    if k.size > 1 and not (np.all(np.diff(k) < 0) or np.all(np.diff(k) > 0)):
        raise ValueError("k must be strictly monotone")
    _, lam, at, _ = _vg_track(sec, Cf, k)
    return _vg_dict(k, lam[at])


def _vg_dict(k: np.ndarray, lam: np.ndarray) -> dict:
    omega, g, U = _lam_to_vg(lam, k[:, None])
    return {"k": k, "U": U, "frequency": omega, "damping": g, "lambda": lam}


def vg_flutter(
    section: SectionParams | None = None,
    C: TheodorsenSpec = "exact",
    k_range: tuple[float, float] = (4.0, 0.002),
    n_k: int = 800,
) -> dict:
    """Linear flutter point by the V-g method.

    The two branches (:func:`vg_curves`) are tracked over ``n_k`` reduced
    frequencies spaced geometrically over ``k_range`` (refined where the
    branches come close). Every zero of g on either branch is a neutral
    (harmonic) solution of the undamped section; the flutter point is the one
    with the lowest speed U = omega/k. The zeros are bracketed on the tracked
    points (sign changes either way, since U need not grow monotonically
    along a branch) and refined with ``scipy.optimize.brentq`` in k (xtol
    1e-13), the branch being followed by continuity inside the bracket.

    Parameters
    ----------
    section : SectionParams, optional
    C : "exact", "jones", callable or complex
    k_range : (float, float)
        Reduced-frequency interval, both > 0. The default (4 to 0.002) covers
        U from below 0.1 to beyond 100 for the sections of interest.
    n_k : int
        Grid size, >= 10.

    Returns
    -------
    dict
        ``speed`` U_F, ``frequency`` omega_F/omega_alpha, ``k`` k_F, ``mode``
        (0 or 1, ordered by frequency at the first k) and ``curves`` (the
        output of :func:`vg_curves` on the grid).

    Raises
    ------
    NoFlutterCrossing
        If g has no zero on either branch in ``k_range``.
    RuntimeError
        If a branch needs g > 0 already at the low-speed end of ``k_range``
        below any zero found (the range must start at a higher k).
    """
    sec = _section(section)
    Cf = _resolve_C(C)
    k0 = check_range("k_range[0]", k_range[0], 0.0, None, lo_open=True)
    k1 = check_range("k_range[1]", k_range[1], 0.0, None, lo_open=True)
    if k0 == k1:
        raise ValueError(f"k_range = {k_range} must span an interval")
    n_k = int(check_range("n_k", n_k, 10, 1e6))
    k = np.geomspace(max(k0, k1), min(k0, k1), n_k)  # decreasing k ~ increasing U
    kf, lam, at, lost = _vg_track(sec, Cf, k)
    omega, g, U = _lam_to_vg(lam, kf[:, None])

    M, Cd, K = structural_matrices(sec)

    def branch_lambda(kk, i, j):
        t = math.log(kk / kf[i]) / math.log(kf[i + 1] / kf[i])
        guess = lam[i, j] + t * (lam[i + 1, j] - lam[i, j])
        if Cd.any():
            return _vg_fixed_point(_vg_matrix(sec, M, kk, Cf), K, Cd, guess)[0]
        ev = _vg_eig(sec, M, K, kk, Cf)[0]
        return ev[np.argmin(abs(ev - guess))]

    def gfun(kk, i, j):
        lm = branch_lambda(kk, i, j)
        return lm.imag / lm.real

    best = None
    for j in range(2):
        for i in sorted(set(sign_changes(g[:, j])) | set(sign_changes(-g[:, j]))):
            kF = scipy.optimize.brentq(
                gfun, kf[i + 1], kf[i], args=(i, j), xtol=1e-13, rtol=4 * np.finfo(float).eps
            )
            lm = branch_lambda(kF, i, j)
            w = 1.0 / math.sqrt(lm.real)
            if best is None or w / kF < best[0]:
                best = (w / kF, w, kF, j)
    for j in range(2):
        first = np.flatnonzero(np.isfinite(g[:, j]))
        if first.size and g[first[0], j] > 0 and (best is None or U[first[0], j] < best[0]):
            raise RuntimeError(
                f"V-g: branch {j} needs g = {g[first[0], j]:.3g} > 0 already at k = {kf[first[0]]:g} "
                f"(U = {U[first[0], j]:.4g}); start k_range at a higher reduced frequency"
            )
    if best is None:
        gg = np.where(np.isfinite(g), g, -np.inf)
        i, j = np.unravel_index(np.argmax(gg), g.shape)
        raise NoFlutterCrossing(
            f"V-g (C = {c_label(C)}): no flutter crossing for k in [{k.min():g}, {k.max():g}] "
            f"(U up to {np.nanmax(U):.4g}): g stays negative on both branches "
            f"(largest g = {gg[i, j]:.3g} at k = {kf[i]:.4g}, U = {U[i, j]:.4g})"
            + "".join(
                f"; branch {jj} could not be continued below k = {k_lost:.6g} (two solutions of the "
                "damped V-g equation merge there)"
                for jj, k_lost in enumerate(lost)
                if k_lost is not None
            )
        )
    speed, w, kF, j = best
    return {"speed": speed, "frequency": w, "k": kF, "mode": j, "curves": _vg_dict(k, lam[at])}
