"""The p-k method of classical flutter: the eigenvalue p whose reduced frequency is that of C(k).

The p-k method of Hassig (1971): the eigenvalue p = sigma + i omega is iterated until the
reduced frequency of Theodorsen's C(k) is that of the root, k = Im p / U.
:func:`pk_eigenvalue` converges one root, :func:`pk_curves` gives the root loci of the two
modes over U, :func:`pk_flutter` the flutter point. The matrices are those of
:mod:`airfoil_rom.flutter_equation`; the branches are followed by continuity
(:mod:`airfoil_rom.branch_tracking`), and the flutter point is the lowest speed at which the
damping of a branch crosses zero, bracketed on the tracked points with the package's one
sign-change scan (:func:`airfoil_rom.flutter.sign_changes`) and refined by Brent's method.

Viscous structural damping (the matrix C_bar of
:func:`airfoil_rom.flutter_equation.structural_matrices`) is exact here: p is the complex
Laplace variable, and the p-k equation (p^2 M_bar + p C_bar + K_bar - Q(p, U, C(k))) u = 0
contains C_bar p directly. With zero damping the solver takes its undamped path unchanged
(the results are bit-identical to those without the damping terms). The p-k branches start
from the damped in-vacuo modes; an overdamped one (zeta near 1) has no oscillatory start,
and p-k refuses it (ValueError).

The p-k equation itself can fold (with Jones' C two solutions of k = Im p / U merge and
vanish as U grows): a p-k branch then jumps to the nearest other solution, or is given up
(NaN) if none is found.

References
----------
H. J. Hassig, "An approximate true damping solution of the flutter equation by
determinant iteration", J. Aircraft 8(11) (1971) 885-889 (the p-k method).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize

from .branch_tracking import ACCEPT, MIN_STEP, extrapolate, march
from .flutter import sign_changes
from .flutter_equation import NoFlutterCrossing, aero_matrix_parts, c_label, structural_matrices
from .parameters import SectionParams, check_range
from .theodorsen import _K_TINY, TheodorsenSpec, _check_array, _resolve_C, _section

__all__ = ["pk_eigenvalue", "pk_curves", "pk_flutter"]

_FREQ_TINY = 1e-8  # below this Im p the p-k root is real (static divergence, not flutter)


def _damping(sec: SectionParams) -> np.ndarray | None:
    """C_bar, or None for an undamped section (then the solvers take their undamped path unchanged)."""
    Cd = structural_matrices(sec)[1]
    return Cd if Cd.any() else None


def _pk_roots(sec: SectionParams, M: np.ndarray, K: np.ndarray, U: float, C: complex) -> np.ndarray:
    """The 4 roots p of (p^2 (M - Q2) + p (C_bar - U Q1) + K - U^2 Q0) u = 0 for fixed C.

    Linearised with z = [u; p u]: [[0, I], [-(K - U^2 Q0), U Q1 - C_bar]] z =
    p [[I, 0], [0, M - Q2]] z. The viscous structural damping C_bar enters
    exactly (p is the Laplace variable of Eq. 6, complex).
    """
    Q2, Q1, Q0 = aero_matrix_parts(sec, C)
    Z, I2 = np.zeros((2, 2)), np.eye(2)
    Cd = _damping(sec)
    A = np.block([[Z, I2], [-(K - U * U * Q0), U * Q1 if Cd is None else U * Q1 - Cd]])
    B = np.block([[I2, Z], [Z, M - Q2]])
    return scipy.linalg.eigvals(A, B)


def _pk_det(sec: SectionParams, M, K, U: float, sigma: float, k: float, Cf) -> complex:
    """Flutter determinant det(p^2 (M - Q2) + p (C_bar - U Q1) + K - U^2 Q0) at p = sigma + i k U, C = C(k).

    For k < 0 the conjugate C(|k|)* is used (C(-k) = C(k)* for a real
    indicial response), so the determinant is conjugate-symmetric in k.
    """
    c = complex(Cf(np.asarray(max(abs(k), _K_TINY))))
    Q2, Q1, Q0 = aero_matrix_parts(sec, c if k >= 0 else c.conjugate())
    p = complex(sigma, k * U)
    D = p * p * (M - Q2) - U * p * Q1 + K - U * U * Q0
    Cd = _damping(sec)
    if Cd is not None:
        D = D + p * Cd
    return complex(D[0, 0] * D[1, 1] - D[0, 1] * D[1, 0])


def _pk_newton(sec: SectionParams, M, K, U: float, p0: complex, Cf, tol: float, max_iter: int) -> complex:
    """p-k root near ``p0`` by Newton's method on the determinant in (Re p, k) (Hassig 1971).

    Hassig's "determinant iteration": the two real unknowns sigma = Re p and
    k = Im p / U make the complex determinant zero. The Jacobian is taken by
    forward differences and the step is halved until |D| decreases. Used where
    the eigenvalue iteration of :func:`_pk_solve` does not settle (two close
    roots exchange the nearest-root choice).
    """
    z = np.array([p0.real, p0.imag / U])
    F = _pk_det(sec, M, K, U, z[0], z[1], Cf)
    for _ in range(max_iter):
        hs = 1e-7 * max(1.0, abs(z[0]))
        hk = 1e-7 * max(1e-3, abs(z[1]))
        Fs = (_pk_det(sec, M, K, U, z[0] + hs, z[1], Cf) - F) / hs
        Fk = (_pk_det(sec, M, K, U, z[0], z[1] + hk, Cf) - F) / hk
        J = np.array([[Fs.real, Fk.real], [Fs.imag, Fk.imag]])
        try:
            dz = np.linalg.solve(J, [-F.real, -F.imag])
        except np.linalg.LinAlgError:
            break
        t = 1.0
        while t > 1e-4:
            zn = z + t * dz
            Fn = _pk_det(sec, M, K, U, zn[0], zn[1], Cf)
            if abs(Fn) < abs(F) or abs(dz[0]) + U * abs(dz[1]) < tol:
                break
            t *= 0.5
        z, F = zn, Fn
        if t * (abs(dz[0]) + U * abs(dz[1])) < tol:
            return complex(z[0], abs(z[1]) * U)
    raise RuntimeError(f"p-k iteration did not converge at U = {U:g} (last p = {complex(z[0], z[1] * U)})")


def _pk_solve(sec: SectionParams, M, K, U: float, p0: complex, Cf, tol: float = 1e-12, max_iter: int = 200):
    """Converged p-k root near ``p0`` and the 4 roots of the final fixed-C problem.

    Hassig's iteration on the reduced frequency: k_n -> the root p nearest the
    previous one of the fixed-C(k_n) problem -> k = |Im p| / U, a scalar fixed
    point r(k) = |Im p(k)|/U - k = 0. The plain iteration (as in Hassig 1971)
    is accelerated by the secant method on r(k), which also converges where the
    plain map is not contracting (low mass ratio, real roots with k -> 0). If
    it does not settle within 40 iterations (two close roots exchanging the
    nearest-root choice), Newton's method on the determinant takes over
    (:func:`_pk_newton`). Returns (p, roots, index of p in roots) or raises
    RuntimeError.
    """
    p = complex(p0)
    k = abs(p.imag) / U
    k_prev = r_prev = None
    for _ in range(min(max_iter, 40)):
        roots = _pk_roots(sec, M, K, U, complex(Cf(np.asarray(max(k, _K_TINY)))))
        i = int(np.argmin(abs(roots - p)))
        p_new = complex(roots[i])
        r = abs(p_new.imag) / U - k
        if abs(p_new - p) < tol and abs(r) * U < tol:
            return p_new, roots, i
        k_next = k + r  # plain fixed-point step: k = |Im p_new| / U
        if k_prev is not None and r != r_prev:
            k_sec = k - r * (k - k_prev) / (r - r_prev)
            if k_sec >= 0.0 and abs(k_sec - k) <= 50.0 * abs(r):
                k_next = k_sec
        k_prev, r_prev = k, r
        p, k = p_new, k_next
    p = _pk_newton(sec, M, K, U, complex(p0), Cf, tol, max_iter)
    roots = _pk_roots(sec, M, K, U, complex(Cf(np.asarray(max(p.imag / U, _K_TINY)))))
    i = int(np.argmin(abs(roots - p)))
    return complex(roots[i]), roots, i


def pk_eigenvalue(
    section: SectionParams | None,
    U: float,
    p0: complex,
    C: TheodorsenSpec = "exact",
    tol: float = 1e-12,
    max_iter: int = 200,
) -> complex:
    """One converged p-k eigenvalue at speed U, starting from the guess ``p0`` (Hassig 1971).

    Iterates on the reduced frequency: p_{n+1} = the root closest to p_n of the
    quadratic eigenproblem (p^2 M_bar + K_bar - Q(p, U, C(k_n))) u = 0 (linearised
    to a 4x4 generalised eigenproblem), k_{n+1} from k = |Im p_{n+1}| / U with
    secant acceleration, until |p_{n+1} - p_n| < tol and the frequency of p is
    that of C to tol.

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
    M, _, K = structural_matrices(sec)
    return _pk_solve(sec, M, K, U, p0, Cf, tol, max_iter)[0]


def _structural_guesses(sec: SectionParams) -> np.ndarray:
    """i omega of the in-vacuo modes with the apparent mass, ascending.

    With viscous damping: the in-vacuo roots of p^2 (M_bar - Q2) + p C_bar + K_bar
    in the upper half-plane, by ascending frequency.
    """
    M, Cd, K = structural_matrices(sec)
    Ma = M - aero_matrix_parts(sec, 1.0)[0]
    if not Cd.any():
        lam = scipy.linalg.eigvals(K, Ma).real
        return 1j * np.sqrt(np.sort(lam))
    Z, I2 = np.zeros((2, 2)), np.eye(2)
    roots = scipy.linalg.eigvals(np.block([[Z, I2], [-K, -Cd]]), np.block([[I2, Z], [Z, Ma]]))
    up = roots[np.argsort(-roots.imag)[:2]]
    return up[np.argsort(up.imag)]


def _pk_track(sec: SectionParams, Cf, U: np.ndarray):
    """p-k branches over the increasing speeds ``U``: (U_fine, p_fine (n, 2), at, lost).

    Starts at min(U[0], 0.05) from the in-vacuo frequencies (with apparent
    mass), where the roots are those frequencies up to O(U); each branch is
    continued from the linear extrapolation of its last two points and a step
    is halved while a branch's converged root is not clearly the nearest root
    to its prediction, the two branches land on the same root, or the
    iteration fails. Where the iteration still fails at a step of 1e-6 of the
    span, the branch has reached a fold of the p-k equation (two solutions of
    k = Im p / U merge and vanish, seen with Jones' C): it jumps to the nearest
    other solution if Newton finds one from a ring of starts, and is given up
    otherwise (NaN from there on; ``lost[j]`` is the last speed it was
    converged at, None if never lost).
    """
    M, _, K = structural_matrices(sec)
    guesses = _structural_guesses(sec)
    if np.any(guesses.imag <= 1e-6 * np.abs(guesses)):
        raise ValueError(
            f"p-k: with zeta_h = {sec.zeta_h:g}, zeta_alpha = {sec.zeta_alpha:g} an in-vacuo mode (with "
            f"apparent mass) is critically damped or overdamped (roots {np.round(guesses, 4)}): the p-k "
            "branches start from oscillatory modes; use smaller damping ratios (valid here: every in-vacuo "
            "mode underdamped) or the V-g method"
        )
    u_start = min(float(U[0]), 0.05)
    grid = U if u_start == U[0] else np.concatenate([[u_start], U])
    P0 = np.array([_pk_solve(sec, M, K, u_start, g, Cf)[0] for g in guesses])
    us, P, at = [u_start], [P0], ([0] if u_start == U[0] else [])
    span = grid[-1] - grid[0]
    h_min, h_lost = MIN_STEP * span, 1e-6 * span
    lost: list = [None, None]
    jumps: list = []

    def jump(un, guess, other):
        """A p-k root at un near ``guess`` found by Newton from a ring of starts (or None).

        Used where a branch ends at a fold of the p-k equation (k = Im p / U
        has two solutions that merge and vanish; seen with Jones' C): the
        locus continues on the nearest other solution, as a jump.
        """
        found = []
        for z in guess + 0.05 * abs(guess) * np.exp(2j * np.pi * np.arange(8) / 8):
            try:
                q = _pk_newton(sec, M, K, un, complex(z), Cf, 1e-12, 60)
            except RuntimeError:
                continue
            if not (np.isfinite(other) and abs(q - other) < 1e-6 * abs(q)):
                found.append(q)
        return min(found, key=lambda q: abs(q - guess)) if found else None

    def step(un, allow_jump=False):
        """(p at un, ok, index of a branch whose iteration failed or None)."""
        pred = extrapolate(us, P, un)
        out, ok = np.full(2, np.nan, dtype=complex), True
        for j in range(2):
            if lost[j] is not None:
                continue
            try:
                p, roots, i = _pk_solve(sec, M, K, un, pred[j], Cf, max_iter=60)
            except RuntimeError:
                q = jump(un, pred[j], out[0] if j == 1 else np.nan) if allow_jump else None
                if q is None:
                    return out, False, j
                jumps.append(un)
                out[j] = q
                continue
            d = np.abs(roots - pred[j])
            ok &= bool(d[i] < ACCEPT * np.delete(d, i).min())
            out[j] = p
        if lost == [None, None]:
            ok &= bool(abs(out[0] - out[1]) > 1e-9 * (abs(out[0]) + abs(out[1])))
        return out, ok, None

    march(grid, us, P, at, step, h_min, h_lost, lost, lambda u: u)
    return np.array(us), np.array(P), np.array(at), lost


def pk_curves(section: SectionParams | None = None, C: TheodorsenSpec = "exact", U=None) -> dict:
    """p-k root loci of the two modes over increasing speeds (Hassig 1971).

    Each mode starts at a low speed from its in-vacuo frequency (with apparent
    mass) and is continued along the speed grid by continuity with step
    refinement (:mod:`airfoil_rom.branch_tracking`), each point converged by
    :func:`pk_eigenvalue`. Branch 0 starts at the lower frequency.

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
        ``damping`` (Re p), ``damping_ratio`` (-Re p / |p|) and ``k`` (Im p / U);
        NaN from the speed on where a branch could not be continued.
    """
    sec = _section(section)
    U = np.linspace(0.1, 10.0, 100) if U is None else _check_array("U", U, 0.0, None, True)
    U = np.atleast_1d(U).astype(float).ravel()
    if U.size > 1 and np.any(np.diff(U) <= 0):
        raise ValueError("U must be strictly increasing")
    _, P, at, _ = _pk_track(sec, _resolve_C(C), U)
    return _pk_dict(U, P[at])


def _pk_dict(U: np.ndarray, P: np.ndarray) -> dict:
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
    U_range: tuple[float, float] = (0.5, 20.0),
    n_U: int = 80,
) -> dict:
    """Linear flutter point by the p-k method (Hassig 1971).

    The p-k loci are tracked over ``n_U`` speeds across ``U_range`` (refined
    where the branches come close); the lowest speed at which Re p of an
    oscillatory branch changes from negative to positive is refined by
    ``scipy.optimize.brentq`` on U (xtol 1e-11), each evaluation converging p
    to 1e-12 from the interpolated bracket. At Re p = 0 the p-k and V-g methods
    solve the same equation, so their flutter points coincide. A tracked real
    root crossing zero (Im p = 0) is static divergence, not flutter: it is not
    taken as the flutter point (and this is no divergence analysis: the real
    root that diverges need not be on a tracked branch). The tracking starts
    at min(U_min, 0.05), and a crossing below U_min is found as well.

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
        ``mode``, ``lost`` (per branch, the speed beyond which it could not
        be continued, or None) and ``curves`` (the output of :func:`pk_curves` on
        the grid, NaN where a branch is lost).

    Raises
    ------
    NoFlutterCrossing
        If no oscillatory branch crosses Re p = 0 in ``U_range``.
    """
    sec = _section(section)
    u0 = check_range("U_range[0]", U_range[0], 0.0, None, lo_open=True)
    u1 = check_range("U_range[1]", U_range[1], u0, None, lo_open=True)
    n_U = int(check_range("n_U", n_U, 3, 1e6))
    Cf = _resolve_C(C)
    M, _, K = structural_matrices(sec)
    U = np.linspace(u0, u1, n_U)
    Uf, P, at, lost = _pk_track(sec, Cf, U)

    def p_at(u, i, j):
        guess = P[i, j] + (P[i + 1, j] - P[i, j]) * (u - Uf[i]) / (Uf[i + 1] - Uf[i])
        return _pk_solve(sec, M, K, u, guess, Cf)[0]

    best, divergence = None, None
    for j in range(2):
        for i in sign_changes(P[:, j].real):
            UF = scipy.optimize.brentq(
                lambda u, i=i, j=j: p_at(u, i, j).real,
                Uf[i],
                Uf[i + 1],
                xtol=1e-11,
                rtol=4 * np.finfo(float).eps,
            )
            pF = p_at(UF, i, j)
            if abs(pF.imag) < _FREQ_TINY:
                if divergence is None or UF < divergence:
                    divergence = UF
                continue
            if best is None or UF < best[0]:
                best = (UF, pF, j)
            break  # U increases along the branch: its first oscillatory crossing is its lowest
    if best is None:
        re = np.where(np.isfinite(P.real), P.real, -np.inf)
        i, j = np.unravel_index(np.argmax(re), re.shape)
        why = (
            f"; only a real root crosses (static divergence near U = {divergence:.6g})" if divergence else ""
        )
        for jj, u_lost in enumerate(lost):
            if u_lost is not None:
                why += (
                    f"; branch {jj} could not be continued beyond U = {u_lost:.6g} "
                    "(no consistent reduced frequency: its root approaches the real axis)"
                )
        raise NoFlutterCrossing(
            f"p-k (C = {c_label(C)}): no flutter crossing for U in [{Uf[0]:g}, {u1:g}]: Re p stays "
            f"negative on both oscillatory branches (largest Re p = {re[i, j]:.3g} at U = {Uf[i]:.4g})" + why
        )
    UF, pF, j = best
    cur = _pk_dict(U, P[at])
    return {
        "speed": UF,
        "frequency": pF.imag,
        "k": pF.imag / UF,
        "mode": j,
        "lost": lost,
        "curves": cur,
    }
